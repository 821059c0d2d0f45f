"""One tour's figures (used by the annealer) and the cheapest return leg (greedy and the speed
DP), with the evaluator's arithmetic under either timing (:mod:`.legs`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import (
    mass_add,
    mass_begin,
    mass_value,
)
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels.common import (
    INF,
    KernelProblem,
    power_row,
    top_level,
)
from uavplan.solvers._kernels.legs import (
    hold_s,
    landing_wh,
    leg_times_s,
    leg_wh,
    stop_wh,
)


@jit
def return_leg_wh(
    problem: KernelProblem, mass_kg: float, length_m: float, row: NDArray[np.float64]
) -> tuple[float, int]:
    """Least energy (Wh) of a leg of ``length_m`` m at ``mass_kg`` kg over the levels the
    mass allows, and that level (inf and -1 if none is allowed); the landing is not counted
    (:func:`.legs.landing_wh`). Under cruise timing the level of least energy per metre
    (``row`` is scratch for the powers), under flight timing the least of
    :func:`.legs.leg_wh` over the levels (its energy is not proportional to the length)."""
    levels_ms = problem.levels_ms
    if not problem.flight:
        level = power_row(
            problem.power_kind,
            problem.power_params,
            mass_kg,
            levels_ms,
            problem.max_takeoff_kg,
            row,
            False,
        )
        if level < 0:
            return INF, -1
        return row[level] * length_m / levels_ms[level] / 3600.0, level
    top = top_level(
        problem.power_kind, problem.power_params, mass_kg, levels_ms, problem.max_takeoff_kg
    )
    best = -1
    best_wh = INF
    for k in range(top + 1):
        e = leg_wh(problem, mass_kg, length_m, levels_ms[k], 0.0)
        if e < best_wh:
            best_wh = e
            best = k
    return best_wh, best


@jit
def tour_eval(
    problem: KernelProblem,
    perm: NDArray[np.int64],
    nv: int,
    lvl: NDArray[np.int64],
    used: NDArray[np.int64],
    mean_deadline_s: float,
    acc: NDArray[np.float64],
) -> tuple[int, float, float, bool]:
    """Fly ``perm[:nv]`` (waypoint indices) at levels ``lvl`` (clipped to what each leg's
    mass allows, written to ``used``); ``acc`` is scratch for the carried mass. Returns
    (misses among visited, lateness: the sum of min(1, delay / mean_deadline_s) over late
    stops, energy Wh, every leg flyable). Times and energies are those of
    :func:`uavplan.schedule.evaluate` under the problem's timing, bit for bit."""
    levels_ms = problem.levels_ms
    nm = mass_begin(acc, problem.takeoff_kg)
    mass = mass_value(acc, nm)
    t = problem.start_s
    e = problem.start_wh
    late = 0.0
    miss = 0
    prev = 0
    ok = True
    for pos in range(nv + 1):
        node = perm[pos] + 1 if pos < nv else 0
        top = top_level(
            problem.power_kind, problem.power_params, mass, levels_ms, problem.max_takeoff_kg
        )
        if top < 0:
            ok = False
            top = 0
        k = min(lvl[pos], top)
        used[pos] = k
        v = levels_ms[k]
        length = problem.dist_m[prev, node]
        pw = 0.0 if problem.flight else power_at(problem.power_kind, problem.power_params, mass, v)
        arrive_dt, ready_dt = leg_times_s(problem, length, v)
        arrival = t + arrive_dt
        e = e + leg_wh(problem, mass, length, v, pw)
        if node != 0:
            deadline = problem.deadline_s[node]
            if arrival > deadline:
                miss += 1
                late += min(1.0, (arrival - deadline) / mean_deadline_s)
            arrived = mass
            nm = mass_add(acc, nm, -problem.payload_kg[node])
            mass = mass_value(acc, nm)
            e = e + stop_wh(problem, node, arrived, mass)
            t = (t + ready_dt) + hold_s(problem, node)
        else:
            e = e + landing_wh(problem, mass)
        prev = node
    return miss, late, e, ok
