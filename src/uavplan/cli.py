"""The ``uavplan`` command: a thin layer over the library.

``main(argv) -> int`` is the testable entry point and the one boundary: every
:class:`~uavplan.errors.UavplanError` a command raises becomes one line on standard error,
``error: <field>: <problem>``, and exit status 2, with no traceback. Any other exception is
a bug and propagates.

``plan``, ``evaluate`` and ``profiles`` are defined here; ``export`` and ``import-plan`` in
:mod:`uavplan.cli_mission`; how results are shown and written in :mod:`uavplan.cli_output`.
"""

from __future__ import annotations

import sys
from importlib import resources
from pathlib import Path
from typing import Annotated, Any

import typer

from uavplan.bench.cli import bench_app
from uavplan.cli_mission import export_cmd, import_plan_cmd, write_pictures
from uavplan.cli_options import (
    AsJson,
    Firmware,
    MinHold,
    Output,
    PlanIterations,
    Png,
    Seed,
    TimeLimit,
    Timing,
)
from uavplan.cli_output import error_line as _error_line
from uavplan.cli_output import make_console, render_plan, write_json
from uavplan.errors import OptionError, UavplanError
from uavplan.flight.cli import flight_app
from uavplan.flight.planning import solve_judged, with_timing
from uavplan.jsonio import dumps_json
from uavplan.power.cli import power_app
from uavplan.problem import Problem, load_problem

try:  # typer >= 0.16 carries its own copy of click
    from typer._click import exceptions as click_exc
except ImportError:  # pragma: no cover - older typer uses click itself
    from click import exceptions as click_exc  # type: ignore[no-redef]
from uavplan.schedule import evaluate
from uavplan.service.cli import serve_app
from uavplan.solvers import METHODS, check_arguments

DEFAULT_EXAMPLE = "campus_deliveries.json"

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Payload-mass-aware trajectory planning for multi-user delivery drones.",
    pretty_exceptions_enable=False,
)
app.add_typer(bench_app, name="bench")
app.add_typer(power_app, name="power")
app.add_typer(serve_app, name="serve")
app.add_typer(flight_app, name="flight")


UserError = OptionError
"""Bad input from the command line (the name the commands have used for it)."""


def example_path(name: str = DEFAULT_EXAMPLE) -> Path:
    """Path of a shipped example problem."""
    return Path(str(resources.files("uavplan") / "examples" / name))


def _load(path: Path | None) -> Problem:
    return load_problem(path if path is not None else example_path())


@app.command("plan")
def plan_cmd(
    problem: Annotated[
        Path | None,
        typer.Argument(
            help="Problem JSON file; default: the shipped campus example.", show_default=False
        ),
    ] = None,
    method: Annotated[str, typer.Option(help=f"One of {', '.join(METHODS)}.")] = "auto",
    time_limit: TimeLimit = 1.0,
    seed: Seed = 0,
    iterations: PlanIterations = None,
    evaluations: Annotated[
        int | None,
        typer.Option(help="Local search (ils) evaluation budget; default: grows with n."),
    ] = None,
    timing: Timing = None,
    firmware: Firmware = None,
    min_hold: MinHold = None,
    as_json: AsJson = False,
    output: Output = None,
    html: Annotated[
        Path | None,
        typer.Option("--html", help="Also write a self-contained HTML page of the plan here."),
    ] = None,
    png: Png = None,
) -> None:
    """Plan the visiting order and per-leg speeds of a problem."""
    if method not in METHODS:
        raise UserError(f"--method: unknown {method!r} (known: {', '.join(METHODS)})")
    options: dict[str, Any] = {}
    if method in ("anneal", "auto") and iterations is not None:
        options["iterations"] = iterations
    if method in ("ils", "auto") and evaluations is not None:
        options["evaluations"] = evaluations
    check_arguments(
        time_limit,
        seed,
        options,
        names={
            "time_limit_s": "--time-limit",
            "seed": "--seed",
            "iterations": "--iterations",
            "evaluations": "--evaluations",
        },
    )
    prob = with_timing(_load(problem), timing, firmware, min_hold)
    _warn_if_compiling(method, prob.n, prob.timing)
    plan = solve_judged(prob, method, time_limit_s=time_limit, seed=seed, **options)
    doc = plan.to_dict()
    if html is not None or png is not None:
        write_pictures(plan, html, png)
    if output is not None:
        write_json(output, doc)
    if as_json:
        typer.echo(dumps_json(doc))
    else:
        render_plan(plan, make_console())


@app.command("evaluate")
def evaluate_cmd(
    problem: Annotated[Path, typer.Argument(help="Problem JSON file.")],
    order: Annotated[str, typer.Option(help="Waypoint ids in flight order, comma-separated.")],
    speeds: Annotated[
        str, typer.Option(help="Speed per leg (m/s), comma-separated; one value for all.")
    ],
    timing: Timing = None,
    firmware: Firmware = None,
    min_hold: MinHold = None,
    as_json: AsJson = False,
    output: Output = None,
) -> None:
    """Judge a given order and speeds with the schedule evaluator."""
    prob = with_timing(load_problem(problem), timing, firmware, min_hold)
    ids = [s.strip() for s in order.split(",") if s.strip()]
    try:
        vals = [float(s) for s in speeds.split(",") if s.strip()]
    except ValueError:
        raise UserError(f"--speeds: not a list of numbers: {speeds!r}") from None
    if len(vals) == 1:
        vals = vals * (len(ids) + 1)
    plan = evaluate(prob, ids, vals)
    if output is not None:
        write_json(output, plan.to_dict())
    if as_json:
        typer.echo(dumps_json(plan.to_dict()))
    else:
        render_plan(plan, make_console())


@app.command("profiles")
def profiles_cmd() -> None:
    """List the shipped drone profiles."""
    from uavplan.power import load_profile, shipped_profiles

    for name in shipped_profiles():
        prof = load_profile(name)
        typer.echo(
            f"{name}: {prof.empty_mass_kg:g} kg empty, MTOM {prof.max_takeoff_mass_kg:g} kg,"
            f" {prof.battery_wh:.1f} Wh, {prof.v_min_ms:g}-{prof.v_max_ms:g} m/s"
        )


app.command("export")(export_cmd)
app.command("import-plan")(import_plan_cmd)


def _warn_if_compiling(method: str, n: int, timing: str) -> None:
    """Say so on standard error when the solver kernels are about to be compiled."""
    from uavplan.solvers import kernels_compiled

    if not kernels_compiled(method, n, timing):
        typer.echo(
            "compiling the solver kernels (first run after an install, about a minute; later"
            " runs start in about a second)...",
            err=True,
        )


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 ok, 2 bad input).

    A :class:`~uavplan.errors.UavplanError` is bad input (or a result the evaluator refused)
    and prints one line; any other exception is a bug and propagates with its traceback.
    """
    args = sys.argv[1:] if argv is None else argv
    try:
        app(args=args, prog_name="uavplan", standalone_mode=False)
    except UavplanError as exc:
        _error_line(str(exc))
        return 2
    except click_exc.NoArgsIsHelpError:
        return 2  # the help has been printed
    except click_exc.UsageError as exc:
        _error_line(exc.format_message())
        return 2
    except typer.Exit as exc:
        return int(exc.exit_code)
    return 0


def run() -> None:
    """Console-script entry point."""
    sys.exit(main())


if __name__ == "__main__":  # ``python -m uavplan.cli``, as ``python -m uavplan``
    run()
