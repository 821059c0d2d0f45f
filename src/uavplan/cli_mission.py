"""The ``uavplan`` commands that write a plan's mission files and pictures (``export``, and
``plan --html/--png``) and read a mission back into a problem (``import-plan``). The
``uavplan`` app (:mod:`uavplan.cli`) registers them."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from uavplan.cli_output import printable, write_json
from uavplan.errors import OptionError
from uavplan.flight.planning import solve_judged
from uavplan.jsonio import dumps_json
from uavplan.problem import load_problem
from uavplan.schedule import Plan

if TYPE_CHECKING:
    from uavplan.formats.mission import MissionOptions


def write_pictures(plan: Plan, html: Path | None, png: Path | None) -> None:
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
            raise OptionError(f"--problem: {plan_file} is itself a problem; give one or the other")
        plan = solve_judged(load_problem(plan_file), "auto", time_limit_s=1.0, seed=0)
    else:
        if problem is None:
            raise OptionError(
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
        raw = read_json(bays, OptionError)
        payload_bays = raw.get("payload_bays") if isinstance(raw, dict) else raw
        if not isinstance(payload_bays, list):
            raise OptionError(f"--bays: {bays} must hold a JSON list of payload bays")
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
        typer.echo(printable(f"ignored {line}"), err=True)
    if output is not None:
        write_json(output, doc)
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
