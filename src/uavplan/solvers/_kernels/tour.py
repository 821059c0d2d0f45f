"""One tour's figures (used by the annealer) and the cheapest return leg (greedy and the speed
DP), with the evaluator's arithmetic under either timing.

Under ``flight`` timing legs and stops are timed and costed by :mod:`.legs`. Under ``cruise``
timing the hot loops keep the arithmetic :mod:`.legs` reduces to (``l / v``, ``P l / v``,
the service hover at the arrival mass) written out: an inlined call that takes the whole
:class:`~.common.KernelProblem` counts a reference to each of its arrays, which costs the
annealer's tour evaluation more than its arithmetic.
"""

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
    top_level,
)
from uavplan.solvers._kernels.labels import home_bound_wh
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
        return home_bound_wh(
            problem.power_kind,
            problem.power_params,
            mass_kg,
            levels_ms,
            problem.max_takeoff_kg,
            length_m,
            row,
        )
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
def flight_leg(
    problem: KernelProblem, mass_kg: float, length_m: float, speed_ms: float
) -> tuple[float, float, float]:
    """Under flight timing, a leg's arrival and ready offsets (s, :func:`.legs.leg_times_s`)
    and its energy (Wh, :func:`.legs.leg_wh`) at ``mass_kg`` kg."""
    arrive_dt, ready_dt = leg_times_s(problem, length_m, speed_ms)
    return arrive_dt, ready_dt, leg_wh(problem, mass_kg, length_m, speed_ms, 0.0)


@jit
def flight_stop(
    problem: KernelProblem, node: int, arrived_kg: float, after_kg: float
) -> tuple[float, float]:
    """Under flight timing, a stop's energy (Wh, :func:`.legs.stop_wh`) and hold (s)."""
    return stop_wh(problem, node, arrived_kg, after_kg), hold_s(problem, node)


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
    power_kind = problem.power_kind
    power_params = problem.power_params
    levels_ms = problem.levels_ms
    service_s = problem.service_s
    dist_m = problem.dist_m
    deadline_s = problem.deadline_s
    payload_kg = problem.payload_kg
    max_takeoff_kg = problem.max_takeoff_kg
    flight = problem.flight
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
        top = top_level(power_kind, power_params, mass, levels_ms, max_takeoff_kg)
        if top < 0:
            ok = False
            top = 0
        k = min(lvl[pos], top)
        used[pos] = k
        v = levels_ms[k]
        length = dist_m[prev, node]
        if flight:
            arrive_dt, ready_dt, e_leg = flight_leg(problem, mass, length, v)
            e = e + e_leg
        else:
            arrive_dt = ready_dt = length / v
            e = e + power_at(power_kind, power_params, mass, v) * length / v / 3600.0
        if node != 0:
            arrival = t + arrive_dt
            if arrival > deadline_s[node]:
                miss += 1
                late += min(1.0, (arrival - deadline_s[node]) / mean_deadline_s)
            arrived = mass
            nm = mass_add(acc, nm, -payload_kg[node])
            mass = mass_value(acc, nm)
            if flight:
                e_stop, hold = flight_stop(problem, node, arrived, mass)
                e = e + e_stop
                t = (t + ready_dt) + hold
            else:
                if service_s[node] > 0:
                    e = (
                        e
                        + power_at(power_kind, power_params, arrived, 0.0)
                        * service_s[node]
                        / 3600.0
                    )
                t = (t + ready_dt) + service_s[node]
        elif flight:
            e = e + landing_wh(problem, mass)
        prev = node
    return miss, late, e, ok
