"""The ``uavplan`` command: a thin layer over the library.

``main(argv) -> int`` is the testable entry point and the one boundary: every
:class:`~uavplan.errors.UavplanError` a command raises becomes one line on standard error,
``error: <field>: <problem>``, and exit status 2, with no traceback. Any other exception is
a bug and propagates.
"""

from __future__ import annotations

import math
import sys
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from uavplan._files import write_text_atomic
from uavplan.bench.cli import bench_app
from uavplan.cli_options import (
    AsJson,
    Firmware,
    Iterations,
    MinHold,
    Output,
    Png,
    Seed,
    TimeLimit,
    Timing,
)
from uavplan.errors import OptionError, UavplanError
from uavplan.flight.cli import flight_app
from uavplan.flight.planning import describe_timing, solve_judged, with_timing
from uavplan.jsonio import dumps_json
from uavplan.power.cli import power_app
from uavplan.problem import Problem, load_problem

try:  # typer >= 0.16 carries its own copy of click
    from typer._click import exceptions as click_exc
except ImportError:  # pragma: no cover - older typer uses click itself
    from click import exceptions as click_exc  # type: ignore[no-redef]
from uavplan.schedule import Plan, evaluate
from uavplan.service.cli import serve_app
from uavplan.solvers import METHODS, check_arguments

if TYPE_CHECKING:
    from uavplan.formats.mission import MissionOptions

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


def _fmt_time(s: float) -> str:
    if not math.isfinite(s):
        return "-"
    m, sec = divmod(s, 60.0)
    return f"{int(m)}:{sec:04.1f}"


def _planning_ms(plan: Plan) -> float:
    """Wall time (ms) the plan took: every solve of a repaired flight-timed plan."""
    repair = plan.stats.get("repair")
    if isinstance(repair, dict) and "total_wall_ms" in repair:
        return float(repair["total_wall_ms"])
    return float(plan.stats.get("wall_ms", float("nan")))


def render_plan(plan: Plan, console: Console) -> None:
    """Print a plan as tables: legs, totals, per-application counts."""
    p = plan.problem
    title = f"{p.name}: {plan.method}" + (" (proven optimal)" if plan.optimal else "")
    if p.timing == "flight":
        title += f", timed as flown: {describe_timing(p.flight)}"
    legs = Table(title=title, title_justify="left")
    for col in (
        "from",
        "to",
        "speed m/s",
        "dist m",
        "arrive",
        "deadline",
        "status",
        "mass kg",
        "energy Wh",
    ):
        legs.add_column(col, justify="left" if col in ("from", "to", "status") else "right")
    stop_by_id = {s.id: s for s in plan.stops}
    for leg in plan.legs:
        stop = stop_by_id.get(leg.to_id)
        status = "" if stop is None else ("[green]met[/]" if stop.met else "[red]missed[/]")
        legs.add_row(
            leg.from_id,
            leg.to_id,
            f"{leg.speed_ms:.1f}",
            f"{leg.distance_m:.0f}",
            _fmt_time(leg.arrive_s),
            "" if stop is None else _fmt_time(stop.deadline_s),
            status,
            f"{leg.mass_kg:.3f}",
            f"{leg.energy_wh + leg.hover_energy_wh:.3f}",
        )
    console.print(legs)
    if not plan.order:
        console.print(
            "[bold red]nothing planned:[/] no waypoint can be visited with a safe return within"
            " the energy budget; every waypoint is missed"
        )
    d = p.drone
    console.print(
        f"met {plan.met}/{p.n}, missed {plan.missed}"
        + (f" (skipped: {', '.join(plan.skipped)})" if plan.skipped else "")
        + f"; energy {plan.energy_wh:.2f} of {plan.energy_budget_wh:.2f} Wh budget"
        f" ({p.start_energy_wh:.2f} Wh {'charge' if p.start is None else 'at the start'}"
        f" - {d.reserve_wh:.2f} Wh reserve),"
        f" {plan.remaining_wh:.2f} Wh left on landing; flight {_fmt_time(plan.duration_s)}"
        f"; planned in {_planning_ms(plan):.1f} ms"
    )
    for v in plan.violations:
        console.print(f"[bold red]infeasible:[/] {v}", highlight=False)
    repair = plan.stats.get("repair")
    if isinstance(repair, dict):
        cuts = ", ".join(f"{x:.2f}" for x in repair.get("budget_reductions_wh", []))
        console.print(
            f"repaired for flight timing: {repair.get('how', '')} (budget reduced by {cuts} Wh)",
            highlight=False,
        )
    apps = Table(title="per application", title_justify="left")
    apps.add_column("app")
    apps.add_column("met", justify="right")
    apps.add_column("missed", justify="right")
    for name, c in plan.apps.items():
        apps.add_row(name, str(c["met"]), str(c["missed"]))
    console.print(apps)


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
    iterations: Iterations = 5000,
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
    if method in ("anneal", "auto"):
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
    _warn_if_compiling(method, prob.n)
    plan = solve_judged(prob, method, time_limit_s=time_limit, seed=seed, **options)
    doc = plan.to_dict()
    if html is not None or png is not None:
        _write_pictures(plan, html, png)
    if output is not None:
        _write_json(output, doc)
    if as_json:
        typer.echo(dumps_json(doc))
    else:
        render_plan(plan, _console())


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
        _write_json(output, plan.to_dict())
    if as_json:
        typer.echo(dumps_json(plan.to_dict()))
    else:
        render_plan(plan, _console())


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


def _write_pictures(plan: Plan, html: Path | None, png: Path | None) -> None:
    """The ``--html`` page and ``--png`` picture of a plan (each written atomically)."""
    from uavplan.formats import require
    from uavplan.formats.export import export
    from uavplan.formats.mission import MissionOptions

    if html is not None:  # both libraries first: a missing one stops before any write
        require("plotly", "html")
    if png is not None:
        require("matplotlib", "plot")
    if html is not None:
        export(plan, "html", MissionOptions(), html)
    if png is not None:
        export(plan, "png", MissionOptions(), png)


@app.command("export")
def export_cmd(
    plan_file: Annotated[
        Path, typer.Argument(help="Plan JSON (from uavplan plan -o), or a problem JSON to plan.")
    ],
    problem: Annotated[
        Path | None,
        typer.Option(
            "--problem", help="The problem the plan JSON was made for (needed for a plan JSON)."
        ),
    ] = None,
    fmt: Annotated[
        str, typer.Option("--format", "-f", help="qgc, wpl, mavlink, geojson, html or png.")
    ] = "qgc",
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="File to write; default: stdout.")
    ] = None,
    altitude: Annotated[
        float | None,
        typer.Option(
            "--altitude",
            help="Cruise altitude above home (m); default: the flight-timed plan's, else 30.",
            show_default=False,
        ),
    ] = None,
    min_hold: Annotated[
        float | None,
        typer.Option(
            "--min-hold",
            help="Least hover at each stop (s); default: the flight-timed plan's, else 2.",
            show_default=False,
        ),
    ] = None,
    release: Annotated[
        str, typer.Option("--release", help="Payload release: gripper, winch, servo or none.")
    ] = "gripper",
    firmware: Annotated[
        str | None,
        typer.Option(
            "--firmware",
            help="px4 or ardupilot; default from the format (wpl: ardupilot, qgc: px4;"
            " mavlink: required).",
        ),
    ] = None,
    vehicle: Annotated[
        str, typer.Option("--vehicle", help="MAV_TYPE name, e.g. quadrotor, hexarotor.")
    ] = "quadrotor",
    origin: Annotated[
        str | None,
        typer.Option("--origin", help="LAT,LON of the depot, for a local-frame (x_m/y_m) problem."),
    ] = None,
    home_alt: Annotated[
        float, typer.Option("--home-alt", help="Home altitude above mean sea level (m).")
    ] = 0.0,
    tiles: Annotated[
        bool, typer.Option("--tiles/--no-tiles", help="HTML: map tiles under a WGS84 route.")
    ] = True,
) -> None:
    """Write a plan as a mission file (QGroundControl .plan, WPL, MAVLink items), GeoJSON,
    an HTML page or a PNG."""
    from uavplan.formats.export import export
    from uavplan.formats.mission import MissionOptions, parse_origin
    from uavplan.formats.planfile import load_plan_json, plan_doc_kind

    if plan_doc_kind(plan_file) == "problem":
        if problem is not None:
            raise UserError(f"--problem: {plan_file} is itself a problem; give one or the other")
        plan = solve_judged(load_problem(plan_file), "auto", time_limit_s=1.0, seed=0)
    else:
        if problem is None:
            raise UserError(
                f"--problem: needed to export the plan {plan_file} (the problem it was made for)"
            )
        plan = load_plan_json(plan_file, load_problem(problem))
    spec = plan.problem.flight if plan.problem.timing == "flight" else None
    options = MissionOptions(
        altitude_m=altitude if altitude is not None else spec.altitude_m if spec else 30.0,
        min_hold_s=min_hold if min_hold is not None else spec.min_hold_s if spec else 2.0,
        release=release,
        firmware=firmware,
        vehicle=vehicle,
        origin=parse_origin(origin),
        home_alt_m=home_alt,
    )
    text = export(plan, fmt, options, output, show_tiles=tiles)
    _warn_px4_gripper(plan, options, fmt)
    if text is not None:
        typer.echo(text, nl=False)


@app.command("import-plan")
def import_plan_cmd(
    mission: Annotated[Path, typer.Argument(help="QGroundControl .plan file.")],
    requests: Annotated[
        Path,
        typer.Option(
            "--requests",
            help="CSV or JSON: seq or id, payload_kg, deadline_s, app, service_s, bay.",
        ),
    ],
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="Problem JSON to write; default: stdout.")
    ] = None,
    drone: Annotated[str, typer.Option("--drone", help="Drone profile name.")] = "quad-1kg",
    name: Annotated[
        str | None, typer.Option("--name", help="Problem name; default: the plan's file name.")
    ] = None,
    bays: Annotated[
        Path | None,
        typer.Option(
            "--bays",
            help="JSON list of the drone's payload bays, for a requests table with a bay column.",
        ),
    ] = None,
) -> None:
    """Make a problem from a QGroundControl plan (home and NAV_WAYPOINTs) and a requests table."""
    from uavplan.formats.qgc import load_plan_file, read_sidecar, to_problem_dict
    from uavplan.jsonio import read_json
    from uavplan.problem import problem_from_dict

    contents = load_plan_file(mission)
    rows = read_sidecar(requests)
    payload_bays = None
    if bays is not None:
        raw = read_json(bays, UserError)
        payload_bays = raw.get("payload_bays") if isinstance(raw, dict) else raw
        if not isinstance(payload_bays, list):
            raise UserError(f"--bays: {bays} must hold a JSON list of payload bays")
    doc = to_problem_dict(
        contents,
        rows,
        name=name or mission.stem,
        drone=drone,
        sidecar=str(requests),
        payload_bays=payload_bays,
    )
    problem_from_dict(doc)  # validate before writing anything
    for line in contents.ignored:
        typer.echo(_printable(f"ignored {line}"), err=True)
    if output is not None:
        _write_json(output, doc)
    else:
        typer.echo(dumps_json(doc))


def _warn_px4_gripper(plan: Plan, options: MissionOptions, fmt: str) -> None:
    """One line on standard error when a PX4 mission releases with DO_GRIPPER, which PX4
    runs only with its payload deliverer enabled."""
    from uavplan.formats.mavlink_items import uses_gripper

    if fmt in ("qgc", "mavlink") and uses_gripper(plan, options, fmt):
        typer.echo(
            "warning: PX4 runs DO_GRIPPER only with its payload deliverer enabled (set"
            " PD_GRIPPER_EN = 1); otherwise it skips the releases silently",
            err=True,
        )


def _warn_if_compiling(method: str, n: int) -> None:
    """Say so on standard error when the solver kernels are about to be compiled."""
    from uavplan.solvers import kernels_compiled

    if not kernels_compiled(method, n):
        typer.echo(
            "compiling the solver kernels (first run after an install, about 20 s; later runs"
            " start in about a second)...",
            err=True,
        )


def _console() -> Console:
    """A console as wide as the terminal, or 160 columns when output is not a terminal."""
    return Console(width=None if sys.stdout.isatty() else 160)


def _write_json(path: Path, doc: dict[str, Any]) -> None:
    """Write JSON atomically: a temporary file next to the target, then a rename."""
    text = dumps_json(doc) + "\n"
    try:
        write_text_atomic(path, text)
    except OSError as exc:
        raise UserError(f"--output: cannot write {path} ({exc.strerror})") from None


def _printable(text: str) -> str:
    """``text`` as one line that standard error can encode (lone surrogates and characters
    the terminal lacks are written as backslash escapes)."""
    line = " ".join(text.splitlines())
    encoding = getattr(sys.stderr, "encoding", None) or "utf-8"
    return line.encode(encoding, "backslashreplace").decode(encoding, "replace")


def _error_line(message: str) -> None:
    """Print ``error: <message>`` as exactly one line that any terminal can show."""
    typer.echo(f"error: {_printable(message) or 'unknown error'}", err=True)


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
