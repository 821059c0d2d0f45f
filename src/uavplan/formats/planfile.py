"""Rebuilding a :class:`~uavplan.schedule.Plan` from plan JSON (``uavplan plan -o``) and its
problem.

Plan JSON carries the problem's name, not the problem, so an export reads both: the plan's
``order`` and its legs' ``speed_ms`` (one per leg, the return leg last) are judged again by
:func:`uavplan.schedule.evaluate`, the single source of truth. The plan must name the same
problem, and the energy it reports must agree with the evaluator's (a plan made for another
version of the problem is refused).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from uavplan.formats import FormatError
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
    if not isinstance(speeds, list) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in speeds
    ):
        raise FormatError(f"{where}.legs[].speed_ms: must all be numbers (m/s)")
    try:
        plan = evaluate(problem, order, [float(v) for v in speeds])
    except ValueError as exc:
        raise FormatError(f"{where}: {exc}") from None
    reported = doc.get("energy_wh")
    if isinstance(reported, int | float) and abs(float(reported) - plan.energy_wh) > max(
        ENERGY_AGREE_WH, 1e-9 * abs(plan.energy_wh)
    ):
        raise FormatError(
            f"{where}.energy_wh: {reported} Wh, but the problem gives {plan.energy_wh:.6f} Wh"
            " for this order and speeds; was the plan made for another version of the problem?"
        )
    method = doc.get("method")
    return plan.with_meta(
        str(method) if isinstance(method, str) else "evaluate",
        bool(doc.get("optimal", False)),
        dict(doc.get("stats") or {}),
    )


def load_plan_json(path: Path, problem: Problem) -> Plan:
    """Read a plan JSON file and re-evaluate it against ``problem``."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FormatError(f"{path}: file does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(f"{path}: cannot be read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise FormatError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    return plan_from_dict(doc, problem, str(path))


def plan_doc_kind(path: Path) -> str:
    """``"problem"`` when ``path`` holds a problem JSON (it has ``waypoints``), else ``"plan"``
    (unreadable files count as plans, so the plan reader reports the error)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return "plan"
    return "problem" if isinstance(doc, dict) and "waypoints" in doc else "plan"
