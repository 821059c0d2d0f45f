"""Greedy kernel: nearest unvisited waypoint first, once per speed level.

Steps: :func:`greedy_kernel` keeps the best tour over the levels; :func:`greedy_tour` builds
the tour of one level, stop by stop the nearest waypoint (:func:`unvisited`) that leaves a
way home; :func:`tick` reads the clock every :data:`~.common.CHECK_EVERY` units of work.
Legs and stops are timed and costed under the problem's timing, as :mod:`.tour` says: the
flight model's in :func:`flight_fit` and :func:`flight_times`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import (
    TERMS,
    mass_add,
    mass_after,
    mass_begin,
    mass_value,
)
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels.common import (
    CHECK_EVERY,
    INF,
    KernelProblem,
    better,
    jit_inline,
    now,
    out_of_time,
    top_level,
)
from uavplan.solvers._kernels.labels import home_bound_wh
from uavplan.solvers._kernels.legs import hold_s, landing_wh, leg_times_s, leg_wh, stop_wh
from uavplan.solvers._kernels.tour import return_leg_wh
from uavplan.tolerances import ENERGY_TOL_WH


@jit_inline
def tick(ticks: NDArray[np.int64], units: int, t0: float, time_limit: float) -> bool:
    """Count ``units`` of work in ``ticks`` (work done, next check) and say whether
    ``time_limit`` (s since ``t0``) ran out, reading the clock only at the checks."""
    ticks[0] += units
    if ticks[0] < ticks[1]:
        return False
    ticks[1] = ticks[0] + CHECK_EVERY
    return out_of_time(t0, time_limit)


@jit_inline
def unvisited(
    dist_row: NDArray[np.float64],
    visited: NDArray[np.bool_],
    cand: NDArray[np.int64],
    cd: NDArray[np.float64],
) -> int:
    """Fill ``cand`` with the unvisited nodes and ``cd`` with their distances (m) in
    ``dist_row``; returns how many."""
    nc = 0
    for j in range(1, visited.size):
        if not visited[j]:
            cand[nc] = j
            cd[nc] = dist_row[j]
            nc += 1
    return nc


@jit
def flight_times(
    problem: KernelProblem, length_m: float, v: float, j: int
) -> tuple[float, float, float]:
    """Under flight timing, the arrival and ready offsets (s) of a leg of ``length_m`` m at
    ``v`` m/s (:func:`.legs.leg_times_s`) and the hold (s) at node ``j``."""
    arrive_dt, ready_dt = leg_times_s(problem, length_m, v)
    return arrive_dt, ready_dt, hold_s(problem, j)


@jit
def flight_fit(
    problem: KernelProblem,
    e: float,
    mass: float,
    length_m: float,
    v: float,
    j: int,
    m2: float,
    row: NDArray[np.float64],
) -> tuple[float, bool]:
    """Under flight timing, the energy (Wh) after flying ``length_m`` m at ``v`` m/s with
    ``mass`` kg from ``e`` Wh used and stopping at node ``j`` (``m2`` kg after its
    release), and whether the way home and the landing still fit the budget then."""
    e2 = e + leg_wh(problem, mass, length_m, v, 0.0)
    e2 = e2 + stop_wh(problem, j, mass, m2)
    e_home, home_level = return_leg_wh(problem, m2, problem.dist_m[j, 0], row)
    fits = (e2 + e_home) + landing_wh(problem, m2) <= problem.budget_wh + ENERGY_TOL_WH
    return e2, home_level >= 0 and fits


@jit_inline
def greedy_tour(
    problem: KernelProblem,
    base: int,
    order: NDArray[np.int64],
    lvl: NDArray[np.int64],
    visited: NDArray[np.bool_],
    cand: NDArray[np.int64],
    cd: NDArray[np.float64],
    acc: NDArray[np.float64],
    scratch: NDArray[np.float64],
    row: NDArray[np.float64],
    ticks: NDArray[np.int64],
    t0: float,
    time_limit: float,
) -> tuple[int, int, float, float, int, bool]:
    """Fill ``order`` and ``lvl`` with the nearest-first tour at level ``base`` (or the
    fastest the mass allows below it), each next stop the nearest after which the way home
    fits, counting work in ``ticks`` (:func:`tick`). Returns (visited count, misses, energy
    Wh so far, mass kg on board, last node, cut by ``time_limit``)."""
    power_kind, power_params = problem.power_kind, problem.power_params
    top_kg = problem.max_takeoff_kg
    dist_m, levels_ms, service_s = problem.dist_m, problem.levels_ms, problem.service_s
    payload_kg, flight, budget_wh = problem.payload_kg, problem.flight, problem.budget_wh
    n = dist_m.shape[0] - 1
    visited[:] = False
    nm = mass_begin(acc, problem.takeoff_kg)
    mass = mass_value(acc, nm)
    t, e = problem.start_s, problem.start_wh
    miss = nv = cur = 0
    while nv < n:
        nc = unvisited(dist_m[cur], visited, cand, cd)
        if tick(ticks, nc, t0, time_limit):
            return nv, miss, e, mass, cur, True
        k = min(base, top_level(power_kind, power_params, mass, levels_ms, top_kg))
        if k < 0:
            break
        v = levels_ms[k]
        pw = power_at(power_kind, power_params, mass, v)
        ph = power_at(power_kind, power_params, mass, 0.0)
        near = np.argsort(cd[:nc], kind="mergesort")
        j, e2, m2 = -1, e, mass
        for a in range(nc):
            if tick(ticks, levels_ms.size, t0, time_limit):
                return nv, miss, e, mass, cur, True
            j = cand[near[a]]
            m2 = mass_after(acc, nm, -payload_kg[j], scratch)
            if flight:
                e2, fits = flight_fit(problem, e, mass, dist_m[cur, j], v, j, m2, row)
            else:
                e2 = e + pw * dist_m[cur, j] / v / 3600.0
                if service_s[j] > 0:
                    e2 = e2 + ph * service_s[j] / 3600.0
                back = dist_m[j, 0]
                e_home, home = home_bound_wh(
                    power_kind, power_params, m2, levels_ms, top_kg, back, row
                )
                fits = home >= 0 and e2 + e_home <= budget_wh + ENERGY_TOL_WH
            if fits:
                break
            j = -1
        if j < 0:
            break
        if flight:
            arrive_dt, ready_dt, hold = flight_times(problem, dist_m[cur, j], v, j)
        else:
            arrive_dt = ready_dt = dist_m[cur, j] / v
            hold = service_s[j]
        if t + arrive_dt > problem.deadline_s[j]:
            miss += 1
        t = (t + ready_dt) + hold
        e, mass = e2, m2
        nm = mass_add(acc, nm, -payload_kg[j])
        order[nv], lvl[nv] = j - 1, k
        nv += 1
        visited[j] = True
        cur = j
    return nv, miss, e, mass, cur, False


@jit
def greedy_kernel(
    problem: KernelProblem,
    time_limit: float,
) -> tuple[NDArray[np.int64], int, NDArray[np.int64], int, int, float, int, bool]:
    """For each speed level L: fly to the nearest unvisited waypoint at L (or the fastest
    level the mass allows below it) as long as the drone can still get home; skip a waypoint
    that does not fit; fly home at the level of least energy. Keep the best of all L.

    When ``time_limit`` (s) runs out, the tour being built flies home from where it is (every
    stop so far kept a way home) and competes with the finished ones.

    Returns (order, visited count, levels per leg, misses, skipped, energy Wh, best L,
    cut by the time limit).
    """
    n = problem.dist_m.shape[0] - 1
    nlev = problem.levels_ms.size
    row = np.empty(nlev)
    best_order = np.zeros(n, dtype=np.int64)
    best_lvl = np.zeros(n + 1, dtype=np.int64)
    best_nv, best_m, best_s, best_e, best_level = 0, n + 1, n + 1, INF, 0
    order = np.zeros(n, dtype=np.int64)
    lvl = np.zeros(n + 1, dtype=np.int64)
    visited = np.zeros(n + 1, dtype=np.bool_)
    cand = np.empty(n, dtype=np.int64)
    cd = np.empty(n)
    acc = np.zeros(TERMS)
    scratch = np.zeros(TERMS)
    ticks = np.array([0, CHECK_EVERY], dtype=np.int64)
    t0 = now()
    cut = False
    for base in range(nlev):
        if cut:
            break
        nv, miss, e, mass, cur, cut = greedy_tour(
            problem, base, order, lvl, visited, cand, cd, acc, scratch, row, ticks, t0, time_limit
        )
        e_home, home_level = return_leg_wh(problem, mass, problem.dist_m[cur, 0], row)
        if home_level < 0:
            continue
        e = (e + e_home) + landing_wh(problem, mass)
        lvl[nv] = home_level
        skipped = n - nv
        total_m = miss + skipped
        if e <= problem.budget_wh + ENERGY_TOL_WH and better(
            total_m, skipped, e, best_m, best_s, best_e
        ):
            best_nv, best_m, best_s, best_e, best_level = nv, total_m, skipped, e, base
            best_order[:] = order
            best_lvl[:] = lvl
    return best_order, best_nv, best_lvl, best_m, best_s, best_e, best_level, cut
