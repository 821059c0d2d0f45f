"""What both baselines share: the constant-speed, full-load approximation a routing library
is told, and the judging of its visiting order by our speed optimizer and evaluator."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uavplan.problem import Problem
from uavplan.schedule import Plan, evaluate
from uavplan.solvers import best_speeds
from uavplan.solvers.base import labelled


@dataclass(frozen=True)
class Approximation:
    """What a routing library is told about the drone.

    Attributes
    ----------
    speed_ms: the one constant speed (m/s): the level of least energy per metre at the
        heaviest mass (the fastest such level on a tie).
    heavy_mass_kg: heaviest mass the drone can have on any leg (kg): take-off mass plus
        every pickup.
    j_per_m: energy per metre (J/m) at ``heavy_mass_kg`` and ``speed_ms``.
    hover_w: hover power (W) at ``heavy_mass_kg``, charged for service times.
    budget_j: the energy budget (J).
    """

    speed_ms: float
    heavy_mass_kg: float
    j_per_m: float
    hover_w: float
    budget_j: float


def approximation(problem: Problem) -> Approximation:
    """The constant-speed, full-load approximation of ``problem``'s energy model."""
    d = problem.drone
    heavy = problem.takeoff_mass_kg + sum(
        -w.payload_kg for w in problem.waypoints if w.payload_kg < 0
    )
    heavy = min(heavy, d.max_takeoff_mass_kg)
    vmax = float(d.power.max_speed_ms(heavy))
    levels = [float(v) for v in d.speed_levels_ms if v <= vmax + 1e-9]
    per_m = np.asarray(d.power.energy_per_m_j(heavy, np.asarray(levels)), dtype=np.float64)
    best = float(per_m.min())
    speed = max(v for v, e in zip(levels, per_m, strict=True) if e <= best * (1 + 1e-12))
    return Approximation(
        speed_ms=speed,
        heavy_mass_kg=heavy,
        j_per_m=float(d.power.energy_per_m_j(heavy, speed)),
        hover_w=float(d.power.hover_power_w(heavy)),
        budget_j=d.energy_budget_wh * 3600.0,
    )


def plan_for_order(
    problem: Problem, order: Sequence[int], method: str, stats: dict[str, object]
) -> Plan:
    """Judge a baseline's visiting ``order`` (waypoint indices) with our energy model.

    ``stats["own_feasible"]`` and ``stats["own_missed"]`` judge the baseline's own plan
    (the order at its constant ``stats["speed_ms"]``) with our evaluator. The order then gets
    its best speed levels from :func:`uavplan.solvers.best_speeds`. If no
    choice of levels fits the energy budget (it should not happen, since the baselines budget
    at the heaviest mass), the longest prefix of the order that fits is flown and the rest is
    skipped; ``stats["truncated"]`` counts the waypoints dropped that way.
    """
    seq = list(order)
    speed = stats.get("speed_ms")
    if isinstance(speed, float):
        own = evaluate(problem, seq, [speed] * (len(seq) + 1))
        stats = {**stats, "own_feasible": own.feasible, "own_missed": own.missed}
    dropped = 0
    while True:
        plan = best_speeds(problem, seq)
        if plan is not None:
            break
        seq.pop()
        dropped += 1
    all_stats = {**stats, "truncated": dropped}
    return labelled(plan, method, optimal=False, stats=all_stats)
