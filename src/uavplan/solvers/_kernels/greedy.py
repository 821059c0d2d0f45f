"""Greedy kernel: nearest unvisited waypoint first, once per speed level."""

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
    now,
    out_of_time,
    top_level,
)
from uavplan.solvers._kernels.legs import hold_s, landing_wh, leg_times_s, leg_wh, stop_wh
from uavplan.solvers._kernels.tour import return_leg_wh
from uavplan.tolerances import ENERGY_TOL_WH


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
    power_kind = problem.power_kind
    power_params = problem.power_params
    dist_m = problem.dist_m
    payload_kg = problem.payload_kg
    deadline_s = problem.deadline_s
    levels_ms = problem.levels_ms
    max_takeoff_kg = problem.max_takeoff_kg
    takeoff_kg = problem.takeoff_kg
    budget_wh = problem.budget_wh
    n = dist_m.shape[0] - 1
    nlev = levels_ms.size
    row = np.empty(nlev)
    best_order = np.zeros(n, dtype=np.int64)
    best_lvl = np.zeros(n + 1, dtype=np.int64)
    best_nv = 0
    best_m = n + 1
    best_s = n + 1
    best_e = INF
    best_level = 0
    order = np.zeros(n, dtype=np.int64)
    lvl = np.zeros(n + 1, dtype=np.int64)
    visited = np.zeros(n + 1, dtype=np.bool_)
    cand = np.empty(n, dtype=np.int64)
    cd = np.empty(n)
    acc = np.zeros(TERMS)
    scratch = np.zeros(TERMS)
    t0 = now()
    work = 0
    next_check = CHECK_EVERY
    cut = False
    for base in range(nlev):
        if cut:
            break
        visited[:] = False
        nm = mass_begin(acc, takeoff_kg)
        mass = mass_value(acc, nm)
        t = problem.start_s
        e = problem.start_wh
        miss = 0
        nv = 0
        cur = 0
        while True:
            nc = 0
            for j in range(1, n + 1):
                if not visited[j]:
                    cand[nc] = j
                    cd[nc] = dist_m[cur, j]
                    nc += 1
            if nc == 0:
                break
            work += nc
            if work >= next_check:
                next_check = work + CHECK_EVERY
                if out_of_time(t0, time_limit):
                    cut = True
                    break
            idx = np.argsort(cd[:nc], kind="mergesort")
            chosen = -1
            top = top_level(
                power_kind,
                power_params,
                mass,
                levels_ms,
                max_takeoff_kg,
            )
            if top >= 0:
                k = min(base, top)
                v = levels_ms[k]
                pw = power_at(power_kind, power_params, mass, v)
                for a in range(nc):
                    work += nlev
                    if work >= next_check:
                        next_check = work + CHECK_EVERY
                        if out_of_time(t0, time_limit):
                            cut = True
                            break
                    j = cand[idx[a]]
                    length = dist_m[cur, j]
                    m2 = mass_after(acc, nm, -payload_kg[j], scratch)
                    e2 = e + leg_wh(problem, mass, length, v, pw)
                    e2 = e2 + stop_wh(problem, j, mass, m2)
                    e_home, home_level = return_leg_wh(problem, m2, dist_m[j, 0], row)
                    if home_level < 0:
                        continue
                    if (e2 + e_home) + landing_wh(problem, m2) <= budget_wh + ENERGY_TOL_WH:
                        chosen = j
                        arrive_dt, ready_dt = leg_times_s(problem, length, v)
                        if t + arrive_dt > deadline_s[j]:
                            miss += 1
                        t = (t + ready_dt) + hold_s(problem, j)
                        e = e2
                        nm = mass_add(acc, nm, -payload_kg[j])
                        mass = m2
                        order[nv] = j - 1
                        lvl[nv] = k
                        nv += 1
                        visited[j] = True
                        cur = j
                        break
            if chosen < 0 or cut:
                break
        e_home, home_level = return_leg_wh(problem, mass, dist_m[cur, 0], row)
        if home_level < 0:
            continue
        e = (e + e_home) + landing_wh(problem, mass)
        lvl[nv] = home_level
        skipped = n - nv
        total_m = miss + skipped
        if e <= budget_wh + ENERGY_TOL_WH and better(total_m, skipped, e, best_m, best_s, best_e):
            best_m = total_m
            best_s = skipped
            best_e = e
            best_nv = nv
            best_level = base
            best_order[:] = order
            best_lvl[:] = lvl
    return best_order, best_nv, best_lvl, best_m, best_s, best_e, best_level, cut
