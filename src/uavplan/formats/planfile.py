"""Rebuilding a :class:`~uavplan.schedule.Plan` from plan JSON (``uavplan plan -o``) and its
problem.

Plan JSON carries the problem's name, not the problem, so an export reads both: the plan's
``order`` and its legs' ``speed_ms`` (one per leg, the return leg last) are judged again by
:func:`uavplan.schedule.evaluate`, the single source of truth. The plan must name the same
problem, and the energy it reports must agree with the evaluator's (a plan made for another
version of the problem is refused). The plan is timed as its ``timing`` and ``flight`` say it
was judged (``uavplan plan --timing/--firmware/--min-hold`` may override the problem file).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from uavplan.errors import FormatError, PlanError
from uavplan.flight.errors import FlightError
from uavplan.flight.spec import spec_from_json
from uavplan.jsonio import as_finite, parse_json, read_json
from uavplan.problem import Problem
from uavplan.schedule import Plan, evaluate

ENERGY_AGREE_WH = 1e-6
"""How far (Wh) the plan file's ``energy_wh`` may be from the re-evaluated energy."""


def plan_from_dict(doc: Any, problem: Problem, where: str = "plan") -> Plan:
    """Re-evaluate a plan JSON document against ``problem``. Raises :class:`FormatError`."""
    if not isinstance(doc, dict):
        raise FormatError(f"{where}: not a plan JSON object")
    if "waypoints" in doc and "order" not in doc:
        raise FormatError(f"{where}: is a problem file, not a plan (make one with uavplan plan -o)")
    name = doc.get("problem")
    if name != problem.name:
        raise FormatError(
            f"{where}.problem: the plan is for {name!r} but the problem is {problem.name!r}"
        )
    order = doc.get("order")
    if not isinstance(order, list) or not all(isinstance(o, str) for o in order):
        raise FormatError(f"{where}.order: missing or not a list of waypoint ids")
    speeds = doc.get("speeds_ms")
    if speeds is None:
        legs = doc.get("legs")
        if not isinstance(legs, list) or not all(isinstance(g, dict) for g in legs):
            raise FormatError(f"{where}.legs: missing or not a list of legs")
        speeds = [g.get("speed_ms") for g in legs]
    values = [as_finite(v) for v in speeds] if isinstance(speeds, list) else [None]
    if not all(v is not None for v in values):
        raise FormatError(f"{where}.legs[].speed_ms: must all be finite numbers (m/s)")
    problem = _timed_as(doc, problem, where)
    try:
        plan = evaluate(problem, order, [float(v) for v in values if v is not None])
    except PlanError as exc:
        raise FormatError(f"{where}: {exc}") from None
    reported = as_finite(doc.get("energy_wh"))
    if "energy_wh" in doc and reported is None:
        raise FormatError(f"{where}.energy_wh: must be a finite number (Wh)")
    if reported is not None and abs(reported - plan.energy_wh) > max(
        ENERGY_AGREE_WH, 1e-9 * abs(plan.energy_wh)
    ):
        raise FormatError(
            f"{where}.energy_wh: {reported} Wh, but the problem gives {plan.energy_wh:.6f} Wh"
            " for this order and speeds; was the plan made for another version of the problem?"
        )
    method = doc.get("method")
    stats = doc.get("stats")
    return replace(
        plan,
        method=str(method) if isinstance(method, str) else "evaluate",
        optimal=bool(doc.get("optimal", False)),
        stats=dict(stats) if isinstance(stats, dict) else {},
    )


def _timed_as(doc: dict[str, Any], problem: Problem, where: str) -> Problem:
    """``problem`` timed as the plan says it was judged (its ``timing`` and ``flight``), so
    that a plan made with ``--timing``, ``--firmware`` or ``--min-hold`` is judged again the
    same way; a plan without ``timing`` keeps the problem's own."""
    timing = doc.get("timing")
    if timing is None:
        return problem
    if timing == "cruise":
        return problem.replace(timing="cruise") if problem.timing != "cruise" else problem
    if timing != "flight":
        raise FormatError(f"{where}.timing: unknown {timing!r} (known: cruise, flight)")
    raw = doc.get("flight")
    if not isinstance(raw, dict):
        raise FormatError(f"{where}.flight: missing; a flight-timed plan names its flight model")
    keys = ("firmware", "altitude_m", "min_hold_s", "params", "fitted")
    try:
        spec = spec_from_json({k: raw[k] for k in keys if k in raw})
    except FlightError as exc:
        raise FormatError(f"{where}.{exc}") from None
    return problem.replace(timing="flight", flight=spec)


def load_plan_json(path: Path, problem: Problem) -> Plan:
    """Read a plan JSON file and re-evaluate it against ``problem``."""
    return plan_from_dict(read_json(path, FormatError), problem, str(path))


def plan_doc_kind(path: Path) -> str:
    """``"problem"`` when ``path`` holds a problem JSON (it has ``waypoints``), else ``"plan"``
    (unreadable files count as plans, so the plan reader reports the error)."""
    try:
        doc = parse_json(path.read_text(encoding="utf-8"), str(path), FormatError)
    except (OSError, UnicodeDecodeError, FormatError):
        return "plan"
    return "problem" if isinstance(doc, dict) and "waypoints" in doc else "plan"
