"""Deadlines that cruise-timed plans report as met but miss when flown.

A plan made under the paper's cruise timing (``l / V`` legs, service-time hovers) is judged
again, same order and speeds, under flight timing for each autopilot (the flight model of
:mod:`uavplan.flight` with its shipped fit, 30 m altitude, 2 s least hold): the deadlines
it reports met that the flight misses, and whether it still fits the energy budget once
the climb, the S-curves, the least holds and the landing are counted.

``bench run`` (cruise timing) stores :func:`flight_check` in each row; ``bench report`` and
``benchmarks/flight_timing_misses.py`` tabulate it with :func:`tabulate`.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from functools import cache
from typing import Any

from uavplan.flight.spec import FlightSpec, spec_from_json
from uavplan.problem import Problem
from uavplan.schedule import Plan, evaluate

FIRMWARES = ("ardupilot", "px4")
"""The autopilots whose flight model judges the cruise plans."""
COLUMNS = ("plans", "met_cruise", "missed_in_flight", "plans_with_a_miss", "infeasible_in_flight")
"""The counts :func:`tabulate` adds up, in table order."""


@cache
def _spec(firmware: str) -> FlightSpec:
    return spec_from_json({"firmware": firmware})


def flight_check(problem: Problem, plan: Plan) -> dict[str, dict[str, Any]]:
    """Per autopilot: the deadlines the cruise-timed ``plan`` reports met
    (``met_cruise``), the ids of those it misses under flight timing (``lost``), and
    whether it is ``feasible`` in flight. Empty for a plan that is not cruise-timed."""
    if problem.timing != "cruise":
        return {}
    met = {s.id for s in plan.stops if s.met}
    out: dict[str, dict[str, Any]] = {}
    for fw in FIRMWARES:
        flown = evaluate(
            problem.replace(timing="flight", flight=_spec(fw)), plan.order, plan.speeds_ms
        )
        out[fw] = {
            "met_cruise": len(met),
            "lost": [s.id for s in flown.stops if s.id in met and not s.met],
            "feasible": flown.feasible,
        }
    return out


def tabulate(
    rows: Iterable[Mapping[str, Any]], keys: Sequence[str] = ("n",)
) -> dict[tuple[Any, ...], list[int]]:
    """Counts (:data:`COLUMNS`) per ``keys`` of the rows and autopilot (the last part of
    each key), from the rows' ``flight_check``; rows without one are left out."""
    out: dict[tuple[Any, ...], list[int]] = defaultdict(lambda: [0] * len(COLUMNS))
    for r in rows:
        check = r.get("flight_check") or {}
        for fw, c in check.items():
            t = out[(*(r[k] for k in keys), fw)]
            lost = len(c["lost"])
            t[0] += 1
            t[1] += int(c["met_cruise"])
            t[2] += lost
            t[3] += lost > 0
            t[4] += bool(r.get("feasible", True)) and not c["feasible"]
    return dict(sorted(out.items(), key=lambda kv: tuple(_order(x) for x in kv[0])))


def _order(x: Any) -> tuple[int, float, str]:
    """Numbers in numeric order before names in alphabetical order."""
    if isinstance(x, int | float) and not isinstance(x, bool):
        return (0, float(x), "")
    return (1, 0.0, str(x))
