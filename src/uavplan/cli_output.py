"""How the ``uavplan`` commands show and write their results: a plan as tables on the terminal
(:func:`render_plan`), JSON written atomically (:func:`write_json`), and the one-line error
(:func:`error_line`) that any terminal can print."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.table import Table

from uavplan._files import write_text_atomic
from uavplan.errors import OptionError
from uavplan.flight.planning import describe_timing
from uavplan.jsonio import dumps_json
from uavplan.schedule import Plan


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


def make_console() -> Console:
    """A console as wide as the terminal, or 160 columns when output is not a terminal."""
    return Console(width=None if sys.stdout.isatty() else 160)


def write_json(path: Path, doc: dict[str, Any]) -> None:
    """Write JSON atomically: a temporary file next to the target, then a rename."""
    text = dumps_json(doc) + "\n"
    try:
        write_text_atomic(path, text)
    except OSError as exc:
        raise OptionError(f"--output: cannot write {path} ({exc.strerror})") from None


def printable(text: str) -> str:
    """``text`` as one line that standard error can encode (lone surrogates and characters
    the terminal lacks are written as backslash escapes)."""
    line = " ".join(text.splitlines())
    encoding = getattr(sys.stderr, "encoding", None) or "utf-8"
    return line.encode(encoding, "backslashreplace").decode(encoding, "replace")


def error_line(message: str) -> None:
    """Print ``error: <message>`` as exactly one line that any terminal can show."""
    typer.echo(f"error: {printable(message) or 'unknown error'}", err=True)
