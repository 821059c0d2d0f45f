"""``uavplan flight``: fit the flight model to traces, check a plan against a flown trace
(a typer sub-app of ``uavplan``).

Bad input raises :class:`~uavplan.flight.errors.FlightError` (or the plan/problem readers'
own errors) with one line; ``uavplan.cli.main`` prints it and exits with status 2. Output is
written atomically.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from uavplan._files import write_text_atomic
from uavplan.cli_options import WriteTo
from uavplan.flight.errors import FlightError

flight_app = typer.Typer(
    no_args_is_help=True,
    help="Flight model: fit it to flight traces, check a plan against a flown trace.",
    pretty_exceptions_enable=False,
)


@flight_app.command("fit")
def fit_cmd(
    traces: Annotated[
        list[Path],
        typer.Argument(help="Traces (.csv/.csv.gz in the SITL layout, .bin, .ulg)."),
    ],
    output: WriteTo,
    firmware: Annotated[
        str | None,
        typer.Option(help="ardupilot or px4; default from the parameters or the mission."),
    ] = None,
) -> None:
    """Fit the flight model's free quantities to traces of one firmware and print the
    per-trace accuracy. Each trace NAME.csv needs NAME.waypoints or NAME.mavlink.json (the
    mission) and NAME.json (the parameters) beside it; logs may carry their parameters."""
    from rich.progress import track

    from uavplan.flight.fit import fit, load_flight

    if firmware is not None and firmware not in ("ardupilot", "px4"):
        raise FlightError(f"--firmware: unknown {firmware!r} (known: ardupilot, px4)")
    flights = [load_flight(t, firmware=firmware) for t in track(traces, "reading traces")]
    result = fit(flights)
    doc = result.to_dict()
    try:
        write_text_atomic(output, json.dumps(doc, indent=2) + "\n")
    except OSError as exc:
        raise FlightError(f"--output: cannot write {output} ({exc.strerror})") from None
    typer.echo(f"{result.firmware}: {len(flights)} traces, rms duration error {result.rms_s:.2f} s")
    for k, v in result.fitted.items():
        typer.echo(f"  {k:20s} {v:9.4f}")
    typer.echo(
        f"{'trace':30s} {'stops':>5s} {'median %':>8s} {'worst s':>7s} {'worst %':>7s}"
        f" {'corners':>7s} {'landing s':>9s}"
    )
    for name, s in result.per_flight.items():
        typer.echo(
            f"{name:30s} {int(s['stops']):5d} {s['stop_median_abs_pct']:8.2f}"
            f" {s['stop_worst_s']:7.1f} {s['stop_worst_pct']:7.2f} {int(s['corners']):7d}"
            f" {s['landing_error_s']:+9.1f}"
        )
    typer.echo(f"wrote {output}")


@flight_app.command("check")
def check_cmd(
    plan: Annotated[Path, typer.Argument(help="Plan JSON (uavplan plan -o).")],
    problem: Annotated[Path, typer.Option("--problem", help="The plan's problem JSON.")],
    trace: Annotated[Path, typer.Option("--trace", help="The flown trace (.csv, .bin, .ulg).")],
    mission: Annotated[
        Path | None,
        typer.Option(help="The mission flown; default NAME.waypoints/NAME.mavlink.json."),
    ] = None,
    params: Annotated[
        Path | None,
        typer.Option(
            "--flight-params",
            help="Flight model (uavplan flight fit -o); default the trace's parameter file"
            " with the shipped fit.",
        ),
    ] = None,
) -> None:
    """Print, per stop, the plan's arrival, the flight model's prediction for the mission
    flown and the flown arrival (seconds from lift-off), against the deadline."""
    from uavplan.flight.checking import check, format_check
    from uavplan.formats.planfile import load_plan_json
    from uavplan.problem import load_problem

    prob = load_problem(problem)
    p = load_plan_json(plan, prob)
    report = check(p, trace, mission=mission, params=params)
    typer.echo(format_check(report))


@flight_app.command("show")
def show_cmd(
    model: Annotated[
        str, typer.Argument(help="ardupilot, px4, or a fit JSON (uavplan flight fit -o).")
    ],
) -> None:
    """Print a flight model: every quantity with its unit, the firmware parameters it comes
    from with their sources, and the phase times of a 1 km leg at 8 m/s."""
    from uavplan.flight import default_params, phases
    from uavplan.flight.fit import load_params
    from uavplan.flight.params import FLIGHT_PARAMS

    fp = default_params(model) if model in ("ardupilot", "px4") else load_params(model)
    typer.echo(f"flight model: {fp.firmware}")
    for k, (unit, meaning) in FLIGHT_PARAMS.items():
        typer.echo(f"  {k:20s} {fp.values[k]:10.4g} {unit:8s} {meaning}")
    typer.echo("firmware parameters:")
    for k, v in fp.firmware_params.items():
        typer.echo(f"  {k:16s} {v:10g}  {fp.sources.get(k, '')}")
    p = fp.packed()
    alt = fp.values["altitude_m"]
    typer.echo(
        f"take-off to {alt:g} m {phases.takeoff_s(p, alt):.1f} s; 1000 m at 8 m/s: arrival"
        f" {phases.arrival_s(p, 1000.0, 8.0):.1f} s, hold starts {phases.leg_s(p, 1000.0, 8.0):.1f}"
        f" s (l / v = 125.0 s); landing from {alt:g} m {phases.landing_s(p, alt, 0.0):.1f} s"
    )
