"""Brute force: every ordered subset, each with its best speeds (labels along the prefix),
its legs and stops timed and costed under the problem's timing
(:mod:`uavplan.solvers._kernels.legs`)."""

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
    T,
    cheapest_leg,
    extend_legs,
    fly_nowhere,
    grow,
    home_bound_wh,
    leg_row,
    leg_times,
    new_pool,
    pareto_keep,
    store,
    trace_back,
)
from uavplan.solvers._kernels.legs import flight_row, hold_s, landing_wh, stop_wh
from uavplan.tolerances import ENERGY_TOL_WH

Masses = tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
]
"""Per depth of the search: the carried mass (kg), its exact partial sums and their count,
and the hover power (W), ramps' energies (J) and peak powers (W) per level at that mass
(:func:`~.legs.flight_row`)."""


@jit
def new_masses(problem: KernelProblem) -> Masses:
    """:data:`Masses` for a search of depth up to n, depth 0 filled (the start)."""
    n = problem.dist_m.shape[0] - 1
    nlev = problem.levels_ms.size
    massd = np.zeros(n + 2)
    accs = np.zeros((n + 2, TERMS))
    nterms = np.zeros(n + 2, dtype=np.int64)
    hovers = np.zeros(n + 2)
    ramps = np.zeros((n + 2, nlev))
    peaks = np.zeros((n + 2, nlev))
    nterms[0] = mass_begin(accs[0], problem.takeoff_kg)
    massd[0] = mass_value(accs[0], nterms[0])
    hovers[0] = flight_row(problem, massd[0], ramps[0], peaks[0])
    return massd, accs, nterms, hovers, ramps, peaks


@jit
def extend_prefix(
    problem: KernelProblem,
    pool: NDArray[np.float64],
    span: tuple[int, int, int, int, int],
    masses: Masses,
    times: tuple[NDArray[np.float64], NDArray[np.float64]],
    row: NDArray[np.float64],
    leg_e: NDArray[np.float64],
    cand: NDArray[np.float64],
) -> tuple[NDArray[np.float64], int]:
    """Extend the labels ``pool[a0:a1]`` at depth ``d`` (``span`` = (a0, a1, d, the node
    there, the next node j)) by the leg to j at every level its mass allows, the stop at j
    included; fills the carried mass after j at depth d + 1. ``times`` are the legs' arrival
    and ready times per level (:func:`~.labels.leg_times`). Returns ``cand`` (grown if needed)
    and the candidate count."""
    a0, a1, d, here, j = span
    massd, accs, nterms, _, ramps, peaks = masses
    mass = massd[d]
    power_row(
        problem.power_kind,
        problem.power_params,
        mass,
        problem.levels_ms,
        problem.max_takeoff_kg,
        row,
        not problem.flight,  # under flight timing a leg's energy is not proportional to l
    )
    ph = power_at(problem.power_kind, problem.power_params, mass, 0.0)
    c = mass_copy(accs[d], nterms[d], accs[d + 1])
    nterms[d + 1] = mass_add(accs[d + 1], c, -problem.payload_kg[j])
    massd[d + 1] = mass_value(accs[d + 1], nterms[d + 1])
    leg_row(problem, mass, problem.dist_m[here, j], row, ph, ramps[d], peaks[d], leg_e)
    stop = (problem.deadline_s[j], stop_wh(problem, j, mass, massd[d + 1]), hold_s(problem, j))
    cand = grow(cand, 0, (a1 - a0) * problem.levels_ms.size)
    nc = extend_legs(
        pool, T, E, pool[:, M], a0, a1, times[0], times[1], (here, j), leg_e, stop, 0.0,
        problem.budget_wh, cand, 0,
    )  # fmt: skip
    return cand, nc


@jit
def close_prefix(
    problem: KernelProblem,
    pool: NDArray[np.float64],
    span: tuple[int, int, int, int],
    masses: Masses,
    row: NDArray[np.float64],
    best: NDArray[np.float64],
    best_order: NDArray[np.int64],
    best_lvl: NDArray[np.int64],
) -> None:
    """Fly the labels ``pool[a1:used]`` at depth ``d``, at waypoint node ``j`` (``span`` =
    (a1, used, d, j)), home at the level of least energy (then land) and keep the best
    closed plan within the budget: ``best`` = (misses, skipped, energy Wh, visited count),
    its order and levels per leg."""
    a1, used, d, j = span
    massd, _, _, hovers, ramps, peaks = masses
    mass = massd[d]
    length = problem.dist_m[j, 0]
    if problem.flight:
        power_row(
            problem.power_kind,
            problem.power_params,
            mass,
            problem.levels_ms,
            problem.max_takeoff_kg,
            row,
            False,
        )
        e_home, level = cheapest_leg(problem, mass, length, row, hovers[d], ramps[d], peaks[d])
        land = landing_wh(problem, mass)
    else:
        e_home, level = home_bound_wh(
            problem.power_kind,
            problem.power_params,
            mass,
            problem.levels_ms,
            problem.max_takeoff_kg,
            length,
            row,
        )
        land = 0.0
    skipped = problem.dist_m.shape[0] - 1 - d
    for a in range(a1, used):
        e_tot = (pool[a, E] + e_home) + land
        m = int(pool[a, M]) + skipped
        if e_tot <= problem.budget_wh + ENERGY_TOL_WH and better(
            m, skipped, e_tot, int(best[0]), int(best[1]), best[2]
        ):
            best[0], best[1], best[2] = m, skipped, e_tot
            best[3] = trace_back(pool, a, best_order, best_lvl)
            best_lvl[d] = level


@jit
def brute_kernel(
    problem: KernelProblem,
    time_limit: float,
) -> tuple[bool, NDArray[np.int64], int, NDArray[np.int64], int, int, float, int]:
    """Depth-first enumeration of every visiting sequence (every permutation of every
    subset), carrying the Pareto labels of each prefix so that each sequence gets its best
    per-leg speeds (:func:`extend_prefix`); each prefix is closed by flying home at least
    energy (:func:`close_prefix`). Only labels over the energy budget are cut.

    Returns (completed, order, visited count, levels per leg, misses, skipped, energy Wh,
    sequences closed).
    """
    n = problem.dist_m.shape[0] - 1
    nlev = problem.levels_ms.size
    row = np.empty(nlev)
    leg_e = np.empty(nlev)
    times = leg_times(problem)
    pool = new_pool(1024)
    pool[0, T] = problem.start_s
    pool[0, E] = problem.start_wh
    cand = np.empty((1024 * nlev, NCOL))
    off = np.zeros(n + 2, dtype=np.int64)  # depth d holds labels [off[d], off[d + 1])
    off[1] = 1
    path = np.zeros(n + 1, dtype=np.int64)  # path[d]: node at depth d (path[0] = depot)
    nxt = np.zeros(n + 2, dtype=np.int64)  # next node to try at each depth
    inpath = np.zeros(n + 1, dtype=np.bool_)
    masses = new_masses(problem)
    e0, level0 = fly_nowhere(problem, row)
    best = np.array([float(n), float(n), e0, 0.0])  # misses, skipped, energy, visited
    best_order = np.zeros(n, dtype=np.int64)
    best_lvl = np.zeros(n + 1, dtype=np.int64)
    best_lvl[0] = level0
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
        a1 = off[depth + 1]
        span = (off[depth], a1, depth, path[depth], j)
        cand, nc = extend_prefix(problem, pool, span, masses, times, row, leg_e, cand)
        if nc == 0:
            continue
        keep = pareto_keep(cand, nc, n)
        pool, used = store(pool, a1, cand, keep, j - 1)
        depth += 1
        path[depth] = j
        inpath[j] = True
        off[depth + 1] = used
        nxt[depth] = 1
        closed += 1
        masses[3][depth] = flight_row(problem, masses[0][depth], masses[4][depth], masses[5][depth])
        close_prefix(problem, pool, (a1, used, depth, j), masses, row, best, best_order, best_lvl)
    nv = int(best[3])
    return completed, best_order, nv, best_lvl, int(best[0]), int(best[1]), best[2], closed
