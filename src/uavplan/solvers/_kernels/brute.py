"""Brute force: every ordered subset, each with its best speeds (labels along the prefix)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import (
    TERMS,
    mass_add,
    mass_begin,
    mass_copy,
    mass_value,
)
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels.common import (
    KernelProblem,
    better,
    now,
    out_of_time,
    power_row,
)
from uavplan.solvers._kernels.labels import (
    NCOL,
    E,
    M,
    extend,
    grow,
    home_bound_wh,
    new_pool,
    pareto_keep,
    store,
    trace_back,
)
from uavplan.tolerances import ENERGY_TOL_WH


@jit
def brute_kernel(
    problem: KernelProblem,
    time_limit: float,
) -> tuple[bool, NDArray[np.int64], int, NDArray[np.int64], int, int, float, int]:
    """Depth-first enumeration of every visiting sequence (every permutation of every
    subset), carrying the Pareto labels of each prefix so that each sequence gets its best
    per-leg speeds; each prefix is closed by flying home at least energy. Only labels over
    the energy budget are cut.

    Returns (completed, order, visited count, levels per leg, misses, skipped, energy Wh,
    sequences closed).
    """
    power_kind = problem.power_kind
    power_params = problem.power_params
    dist_m = problem.dist_m
    payload_kg = problem.payload_kg
    deadline_s = problem.deadline_s
    service_s = problem.service_s
    levels_ms = problem.levels_ms
    max_takeoff_kg = problem.max_takeoff_kg
    takeoff_kg = problem.takeoff_kg
    budget_wh = problem.budget_wh
    n = dist_m.shape[0] - 1
    nlev = levels_ms.size
    row = np.empty(nlev)
    pool = new_pool(1024)
    cand = np.empty((1024 * nlev, NCOL))
    off = np.zeros(n + 2, dtype=np.int64)  # depth d holds labels [off[d], off[d + 1])
    off[1] = 1
    path = np.zeros(n + 1, dtype=np.int64)  # path[d]: node at depth d (path[0] = depot)
    nxt = np.zeros(n + 2, dtype=np.int64)  # next node to try at each depth
    massd = np.zeros(n + 2)
    accs = np.zeros((n + 2, TERMS))  # the carried mass at each depth, as exact partials
    nterms = np.zeros(n + 2, dtype=np.int64)
    inpath = np.zeros(n + 1, dtype=np.bool_)
    nterms[0] = mass_begin(accs[0], takeoff_kg)
    massd[0] = mass_value(accs[0], nterms[0])
    best_m = n
    best_s = n
    best_e = 0.0
    best_nv = 0
    best_order = np.zeros(n, dtype=np.int64)
    best_lvl = np.zeros(n + 1, dtype=np.int64)
    start_home_level = power_row(
        power_kind,
        power_params,
        takeoff_kg,
        levels_ms,
        max_takeoff_kg,
        row,
        False,
    )
    best_lvl[0] = max(start_home_level, 0)
    closed = 1
    depth = 0
    nxt[0] = 1
    t0 = now()
    steps = 0
    completed = True
    while depth >= 0:
        steps += 1
        if (steps & 255) == 0 and out_of_time(t0, time_limit):
            completed = False
            break
        j = nxt[depth]
        while j <= n and inpath[j]:
            j += 1
        if j > n:
            depth -= 1
            if depth >= 0:
                inpath[path[depth + 1]] = False
            continue
        nxt[depth] = j + 1
        mass = massd[depth]
        power_row(
            power_kind,
            power_params,
            mass,
            levels_ms,
            max_takeoff_kg,
            row,
            True,
        )
        ph = power_at(power_kind, power_params, mass, 0.0)
        a0 = off[depth]
        a1 = off[depth + 1]
        cand = grow(cand, 0, (a1 - a0) * nlev)
        nc = extend(
            pool,
            a0,
            a1,
            row,
            levels_ms,
            dist_m[path[depth], j],
            deadline_s[j],
            service_s[j],
            ph,
            0.0,
            budget_wh,
            cand,
            0,
        )
        if nc == 0:
            continue
        keep = pareto_keep(cand, nc, n)
        pool, used = store(pool, a1, cand, keep, j - 1)
        depth += 1
        path[depth] = j
        inpath[j] = True
        c = mass_copy(accs[depth - 1], nterms[depth - 1], accs[depth])
        nterms[depth] = mass_add(accs[depth], c, -payload_kg[j])
        massd[depth] = mass_value(accs[depth], nterms[depth])
        off[depth + 1] = used
        nxt[depth] = 1
        closed += 1
        e_home, home_level = home_bound_wh(
            power_kind,
            power_params,
            massd[depth],
            levels_ms,
            max_takeoff_kg,
            dist_m[j, 0],
            row,
        )
        skipped = n - depth
        for a in range(a1, used):
            e_tot = pool[a, E] + e_home
            m = int(pool[a, M]) + skipped
            if e_tot <= budget_wh + ENERGY_TOL_WH and better(
                m, skipped, e_tot, best_m, best_s, best_e
            ):
                best_m = m
                best_s = skipped
                best_e = e_tot
                best_nv = trace_back(pool, a, best_order, best_lvl)
                best_lvl[depth] = home_level
    return completed, best_order, best_nv, best_lvl, best_m, best_s, best_e, closed
