"""Planning a problem whatever its timing: our solvers directly, l / V solvers repaired.

Every solver of :data:`uavplan.solvers.SOLVERS` times and costs legs and stops with the
problem's own timing (its kernels call the flight model under ``flight`` timing), so a
flight-timed problem is solved as it is (:func:`solve_judged`), and ``exact`` and ``brute``
prove their optimum under it.

A solver that knows only ``l / V`` (the routing baselines of the bench) is wrapped by
:func:`judge_repaired`: the problem is solved under ``cruise`` timing and the plan found is
judged again, same order and speeds, under the problem's flight timing by
:func:`uavplan.schedule.evaluate`: its times, energy, misses and feasibility are those of the
flight, it is never labelled optimal, and its ``stats`` say ``"optimised_under": "cruise"``.
``l / V`` does not count the climb, the acceleration and braking of every leg, the settle and
least hold at a stop or the landing, so the plan found may need more energy in flight than
the budget holds. Such a plan is repaired, never returned infeasible: the problem is solved
again under cruise timing with the energy budget reduced (the reserve raised) by the flight
overheads, first by those of the plan found (its flight energy minus its cruise energy),
then, while the plan judged in flight still exceeds the budget, by more (the excess over the
budget and a quarter of the new plan's overheads added), and finally by a bound of the
overheads of any plan (:func:`overhead_bound_wh`). When no attempt is feasible the plan that
visits nothing is returned. ``stats["repair"]`` says how the plan returned was obtained (with
the wall time of every solve, ``total_wall_ms``: each re-solve has the caller's time limit,
so a repaired plan takes up to ``REPAIR_ATTEMPTS + 2`` times it).

:func:`with_timing` applies the command line's ``--timing``, ``--firmware`` and
``--min-hold`` to a problem, the same way for ``plan``, ``evaluate``, ``bench run`` and the
plan JSON that ``export`` reads back.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import Any

from uavplan.errors import OptionError, ProblemError
from uavplan.flight import energy as flight_energy
from uavplan.flight.errors import FlightError
from uavplan.flight.spec import TIMINGS, FlightSpec, spec_from_json
from uavplan.power.kernel import power_at
from uavplan.problem import Problem, direct_return
from uavplan.schedule import Plan, evaluate

REPAIR_ATTEMPTS = 3
"""Re-solves with a reduced budget before the bound of the overheads is tried."""

Solver = Callable[[Problem], Plan]
"""Solves a cruise-timed problem (the solver's options bound in)."""


def with_timing(
    problem: Problem,
    timing: str | None = None,
    firmware: str | None = None,
    min_hold_s: float | None = None,
) -> Problem:
    """``problem`` with the command line's timing options applied (None: as the file says).

    ``timing`` replaces the problem's ``timing``; ``firmware`` and ``min_hold_s`` replace its
    flight model's autopilot and least hold (s) and need flight timing. Flight timing on a
    problem without a ``flight`` object needs ``firmware``. Raises :class:`OptionError` with
    one line naming the option.
    """
    if timing is not None and timing not in TIMINGS:
        raise OptionError(f"--timing: unknown {timing!r} (known: {', '.join(TIMINGS)})")
    if firmware is not None and firmware not in ("ardupilot", "px4"):
        raise OptionError(f"--firmware: unknown {firmware!r} (known: ardupilot, px4)")
    mode = timing if timing is not None else problem.timing
    if mode == "cruise":
        if min_hold_s is not None or firmware is not None:
            option = "--min-hold" if min_hold_s is not None else "--firmware"
            raise OptionError(
                f"{option}: applies to flight timing only (cruise timing counts service_s at"
                " a stop, the paper's l / V); give --timing flight"
            )
        return problem if problem.timing == "cruise" else problem.replace(timing="cruise")
    spec = problem.flight
    if spec is None and firmware is None:
        raise OptionError(
            "--firmware: flight timing needs the autopilot (ardupilot or px4); the problem"
            " names none (its flight.firmware)"
        )
    if firmware is not None or min_hold_s is not None:
        raw: dict[str, Any] = spec.to_dict() if spec is not None else {}
        if firmware is not None and spec is not None and firmware != spec.firmware:
            # the other autopilot's parameters do not carry over
            raw = {k: v for k, v in raw.items() if k in ("altitude_m", "min_hold_s")}
        if firmware is not None:
            raw["firmware"] = firmware
        if min_hold_s is not None:
            raw["min_hold_s"] = min_hold_s
        try:
            spec = spec_from_json(raw)
        except FlightError as exc:
            raise OptionError(f"--min-hold: {exc}") from None
    if spec is problem.flight and problem.timing == "flight":
        return problem
    return problem.replace(timing="flight", flight=spec)


def solve_judged(problem: Problem, method: str = "auto", **options: Any) -> Plan:
    """:func:`uavplan.solve`: every solver plans under the problem's own timing."""
    from uavplan.solvers import solve

    return solve(problem, method, **options)


def judge_repaired(problem: Problem, solver: Solver) -> Plan:
    """The plan ``solver`` (which knows only ``l / V`` timing) finds, judged under
    ``problem``'s timing and repaired to fit the energy budget in flight (see the module)."""
    if problem.timing == "cruise":
        return solver(problem)
    t0 = time.perf_counter()
    cruise = problem.replace(timing="cruise")
    found = solver(cruise)
    judged = _judge(problem, found, {})
    if judged.feasible:
        return judged
    reduction = max(judged.energy_wh - found.energy_wh, 0.0)
    tried: list[float] = []
    bound = overhead_bound_wh(problem)
    for attempt in range(REPAIR_ATTEMPTS + 1):
        if attempt == REPAIR_ATTEMPTS or reduction > bound:
            reduction = bound
        tried.append(round(reduction, 6))
        smaller = _with_budget_reduced(cruise, reduction)
        if smaller is None:
            break
        found = solver(smaller)
        repair = {
            "budget_reductions_wh": list(tried),
            "attempts": len(tried),
            "total_wall_ms": round((time.perf_counter() - t0) * 1e3, 3),
        }
        judged = _judge(problem, found, repair)
        if judged.feasible:
            return judged
        if reduction >= bound:
            break
        excess = judged.energy_wh - problem.energy_budget_wh
        reduction = reduction + max(excess, 0.0) + max(judged.energy_wh - found.energy_wh, 0.0) / 4
    return _nothing(
        problem,
        {
            "budget_reductions_wh": tried,
            "attempts": len(tried),
            "total_wall_ms": round((time.perf_counter() - t0) * 1e3, 3),
        },
    )


def overhead_bound_wh(problem: Problem) -> float:
    """A bound (Wh) of the energy flight timing adds to any plan's ``l / V`` energy: the
    take-off and the landing at the take-off mass, and for each waypoint the largest extra
    of a stop (least hold and settle over the service time's hover) and of a leg (the
    jerk-limited profile over ``l / V``, over the speed levels and the problem's leg
    lengths), plus one leg more for the return. Masses are bounded by the heaviest the plan
    can fly (the take-off mass, or more with pickups)."""
    spec = problem.flight
    if spec is None:
        return 0.0
    fp = spec.params.packed()
    d = problem.drone
    kind, pp = d.power.kind, d.power.params
    pickups = sum(-w.payload_kg for w in problem.waypoints if w.payload_kg < 0)
    mass = problem.takeoff_mass_kg + pickups
    alt = spec.altitude_m
    fixed = flight_energy.takeoff_energy_j(fp, kind, pp, mass, alt)
    fixed += flight_energy.landing_energy_j(fp, kind, pp, mass, alt, 0.0)
    stop = max(  # the cruise hover of the service time is not subtracted: a looser bound
        flight_energy.stop_energy_j(fp, kind, pp, mass, spec.hover_s(w.service_s))
        for w in problem.waypoints
    )
    lengths = sorted({float(x) for x in problem.leg_distances_m.ravel()})
    leg = 0.0
    for v in (float(x) for x in d.speed_levels_ms):
        pw = float(power_at(kind, pp, mass, v))
        for length in lengths:
            extra = flight_energy.leg_energy_j(fp, kind, pp, mass, length, v) - pw * length / v
            leg = max(leg, extra)
    n = problem.n
    return (fixed + n * stop + (n + 1) * leg) / 3600.0


def _with_budget_reduced(problem: Problem, reduction_wh: float) -> Problem | None:
    """``problem`` with its reserve raised by ``reduction_wh``; None when nothing is left."""
    if not reduction_wh < problem.energy_budget_wh:
        return None
    d = problem.drone
    try:
        return problem.replace(drone=dataclasses.replace(d, reserve_wh=d.reserve_wh + reduction_wh))
    except ProblemError:  # with a start state: not even the way home fits any more
        return None


def _judge(problem: Problem, found: Plan, repair: dict[str, Any]) -> Plan:
    stats = {**found.stats, "optimised_under": "cruise"}
    if repair:
        stats["repair"] = {
            **repair,
            "how": "solved under cruise timing with the energy budget reduced by the flight"
            " overheads, then judged under flight timing",
        }
    return evaluate(
        problem, found.order, found.speeds_ms, method=found.method, optimal=False, stats=stats
    )


def _nothing(problem: Problem, repair: dict[str, Any]) -> Plan:
    """The plan that visits nothing (flies straight home), judged under flight timing."""
    v, _ = direct_return(problem)
    stats = {
        "optimised_under": "cruise",
        "status": "complete",
        "repair": {
            **repair,
            "how": "no plan solved under cruise timing with a reduced budget fits the energy"
            " budget in flight; every waypoint is skipped",
        },
    }
    return evaluate(problem, [], [v], method="repair", optimal=False, stats=stats)


def describe_timing(spec: FlightSpec | None) -> str:
    """``cruise`` or ``flight (ardupilot, 2 s least hold)`` for a plan's heading."""
    if spec is None:
        return "cruise"
    return f"flight ({spec.firmware}, {spec.min_hold_s:g} s least hold)"
