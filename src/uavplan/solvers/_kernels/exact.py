"""Exact: label-setting dynamic programming over (visited set, last waypoint), with legs and
stops timed and costed under the problem's timing (:mod:`uavplan.solvers._kernels.legs`):
the layers and the kernel; the bounds are in :mod:`.exact_bounds`, the steps on one visited
set in :mod:`.exact_steps`, the sets' bookkeeping in :mod:`.exact_sets`."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import TERMS, set_mass
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels.common import (
    CHECK_EVERY,
    KernelProblem,
    better,
    now,
    out_of_time,
    power_row,
)
from uavplan.solvers._kernels.exact_bounds import Bounds, completion_bound, run_bounds
from uavplan.solvers._kernels.exact_sets import (
    LayerTables,
    binomials,
    cruise_set_tables,
    fill_set_tables,
    flight_set_tables,
    layer_tables,
    new_layer_tables,
    next_subset,
    trail_back,
)
from uavplan.solvers._kernels.exact_steps import (
    BASE,
    BEST_E,
    BEST_LABEL,
    BEST_M,
    BEST_S,
    CREATED,
    IMPROVED,
    INCUMBENT_OPTIMAL,
    LIVE,
    NEXT_CHECK,
    PREV_BASE,
    STATUS,
    STOPPED_BY_LABELS,
    STOPPED_BY_TIME,
    USED,
    WORK,
    Layer,
    Trail,
    extend_from_set,
    flight_set_legs,
    predecessor_runs,
)
from uavplan.solvers._kernels.labels import (
    NCOL,
    cheapest_leg,
    fly_nowhere,
)
from uavplan.solvers._kernels.legs import flight_row

__all__ = [
    "IMPROVED",
    "INCUMBENT_OPTIMAL",
    "STOPPED_BY_LABELS",
    "STOPPED_BY_TIME",
    "exact_kernel",
]


@jit
def run_layer(
    problem: KernelProblem,
    k: int,
    binom: NDArray[np.int64],
    bounds: Bounds,
    prev: Layer,
    prev_tables: LayerTables,
    cur: Layer,
    tables: LayerTables,
    trail: Trail,
    cand: tuple[NDArray[np.float64], NDArray[np.int64]],
    best: NDArray[np.float64],
    ctr: NDArray[np.int64],
    completion: tuple[int, bool, float],
    limits: tuple[float, float, int],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Build layer ``k`` (``cur``, ``tables``) from layer ``k - 1`` (``prev``,
    ``prev_tables``): each predecessor set in rank order that holds labels fills the tables
    of the sets it reaches (:func:`~.exact_sets.fill_set_tables`, with ``completion``) and
    extends its labels to them (:func:`extend_from_set`); ``limits`` = (start of the clock,
    time limit s, label cap): the clock is read every :data:`CHECK_EVERY` units of work
    (sets and candidates). Updates ``best`` and the counters ``ctr``; returns ``cand`` (the
    candidates and scratch indices, grown if needed)."""
    n = problem.dist_m.shape[0] - 1
    nlev = problem.levels_ms.size
    flight = problem.flight
    t0, time_limit, max_labels = limits
    p_mass, _, _, _, p_ramp, p_peak = prev_tables
    _, ret_p, ret_v, lb_epm, _, _ = tables
    scratch = (np.empty(nlev), np.empty(nlev), np.empty(n + 2))
    row = scratch[0]
    fill_row, acc = np.empty(nlev), np.zeros(TERMS)
    size = n + 1 if flight else 1
    flight_legs, state = np.empty((size, size, nlev)), np.empty((n + 1, 3))
    legs = (bounds[0], bounds[1], flight_legs)
    nodes = (problem.deadline_s, problem.hold_s, problem.service_s)
    ctr[BASE], ctr[PREV_BASE] = cur[2], prev[2]
    sp = (1 << (k - 1)) - 1
    for rp in range(binom[n, k - 1]):
        if rp > 0:
            sp = next_subset(sp)
        npred, live = predecessor_runs(prev[3], rp, sp, k, n)
        ctr[WORK] += 1
        if ctr[WORK] >= ctr[NEXT_CHECK]:
            ctr[NEXT_CHECK] = ctr[WORK] + CHECK_EVERY
            if out_of_time(t0, time_limit):
                ctr[STATUS] = STOPPED_BY_TIME
                break
        if npred == 0:
            continue
        fill_set_tables(problem, binom, sp, completion, tables, fill_row, acc)
        mass_p = p_mass[rp]
        if flight:  # energy is not proportional to l: no level is dominated
            power_row(
                problem.power_kind, problem.power_params, mass_p, problem.levels_ms,
                problem.max_takeoff_kg, row, False,
            )  # fmt: skip
        else:  # the row filled with the set's tables (k > 1), or the start's
            for lv in range(nlev):
                row[lv] = p_ramp[rp, lv]
        hover = power_at(problem.power_kind, problem.power_params, mass_p, 0.0)
        if flight:
            parts = (hover, p_ramp[rp], p_peak[rp])
            flight_set_legs(
                problem, binom, k, sp, live, mass_p, row, parts, tables, flight_legs, state,
                bounds[4],
            )  # fmt: skip
        cand = extend_from_set(
            problem.dist_m, problem.levels_ms, nodes, bounds[2], binom, legs,
            (prev[0], prev[1], prev[3]), (cur[0], cur[1], cur[3]), (ret_p, ret_v, lb_epm),
            (bounds[3], state), trail,
            (rp, sp, k, npred, max_labels, hover, problem.budget_wh, 0.0), flight,
            scratch, cand, best, ctr,
        )  # fmt: skip
        if ctr[STATUS] != IMPROVED:
            break
    return cand


@jit
def home_level(
    problem: KernelProblem, mass_kg: float, length_m: float, row: NDArray[np.float64]
) -> int:
    """The level of the way home of ``length_m`` m at ``mass_kg`` that the closing counts:
    least energy per metre under cruise timing, least energy of the leg under flight
    timing (:func:`home_wh`); ``row`` is scratch space."""
    level = power_row(
        problem.power_kind,
        problem.power_params,
        mass_kg,
        problem.levels_ms,
        problem.max_takeoff_kg,
        row,
        False,
    )
    if not problem.flight:
        return level
    ramp = np.empty(row.size)
    peak = np.empty(row.size)
    hover = flight_row(problem, mass_kg, ramp, peak)
    return cheapest_leg(problem, mass_kg, length_m, row, hover, ramp, peak)[1]


@jit
def trace_plan(
    problem: KernelProblem, best_label: int, trail: Trail
) -> tuple[NDArray[np.int64], int, NDArray[np.int64]]:
    """The order, visited count and levels per leg (the way home as the closing counted it)
    of trail entry ``best_label`` (-1: fly nowhere, home at once; -2: none, the incumbent
    stands)."""
    n = problem.dist_m.shape[0] - 1
    row = np.empty(problem.levels_ms.size)
    acc = np.zeros(TERMS)
    order = np.zeros(n, dtype=np.int64)
    lvls = np.zeros(n + 1, dtype=np.int64)
    nv = 0
    if best_label > 0:
        nv = trail_back(trail[0], trail[1], trail[2], best_label, order, lvls)
        sfin = 0
        for d in range(nv):
            sfin |= 1 << order[d]
        mass = set_mass(problem.takeoff_kg, problem.payload_kg, sfin, acc)
        lvls[nv] = home_level(problem, mass, problem.dist_m[order[nv - 1] + 1, 0], row)
    elif best_label == -1:
        lvls[0] = fly_nowhere(problem, row)[1]
    return order, nv, lvls


@jit
def layer_zero(problem: KernelProblem) -> Layer:
    """Layer 0: the empty set, whose one label (trail entry 0) is the start at the depot,
    at the take-off's end (time s, energy Wh)."""
    pool = np.zeros((1, LIVE))
    pool[0, 0] = problem.start_s
    pool[0, 1] = problem.start_wh
    runs = np.zeros(2, dtype=np.int32)
    runs[1] = 1
    return pool, np.zeros(1, dtype=np.int8), 0, runs


@jit
def exact_kernel(
    problem: KernelProblem,
    ub_m: int,
    ub_s: int,
    ub_e: float,
    time_limit: float,
    max_labels: int,
) -> tuple[int, NDArray[np.int64], int, NDArray[np.int64], int, int, float, int, int]:
    """Proven optimum over the speed levels; see :mod:`uavplan.solvers.exact` for the
    recurrence. ``(ub_m, ub_s, ub_e)`` is the objective of a known feasible plan (the
    incumbent) used for pruning.

    The visited sets are handled layer by layer (by size, :func:`run_layer`), so that only
    two layers' tables are held at a time (:func:`~.exact_sets.layer_tables`), and only the
    two layers' labels are kept whole (misses, time, energy); every label stored leaves a
    trail entry (parent entry, leg level, waypoint: 6 bytes) from which the best plan is
    traced back (:func:`trace_plan`).

    Returns (status, order, visited count, levels per leg, misses, skipped, energy Wh,
    labels stored, labels created). Status: :data:`IMPROVED`, :data:`INCUMBENT_OPTIMAL`,
    :data:`STOPPED_BY_TIME` or :data:`STOPPED_BY_LABELS`; when stopped, the plan returned
    (if any) is the best found.
    """
    t0 = now()
    n = problem.dist_m.shape[0] - 1
    nlev = problem.levels_ms.size
    binom = binomials(n)
    drops, have_pickups, lb_epm_all = completion_bound(problem)
    bounds = run_bounds(problem, drops)
    # room for every label allowed: memory pages are only taken up as entries are written
    cap = max(max_labels, 1) + 1
    trail = (
        np.empty(cap, dtype=np.int32),
        np.empty(cap, dtype=np.int8),
        np.empty(cap, dtype=np.int8),
    )
    trail[0][0], trail[1][0], trail[2][0] = -1, 0, -1
    cand = (np.empty((4 * nlev, NCOL)), np.empty((2, 4 * nlev), dtype=np.int64))
    best = np.array([float(ub_m), float(ub_s), ub_e, -2.0])  # entry -2: the incumbent stands
    e0 = fly_nowhere(problem, np.empty(nlev))[0]
    if better(n, n, e0, ub_m, ub_s, ub_e):
        best[:] = (float(n), float(n), e0, -1.0)  # entry -1: fly nowhere
    ctr = np.zeros(7, dtype=np.int64)
    ctr[USED] = 1
    ctr[NEXT_CHECK] = CHECK_EVERY
    prev = layer_zero(problem)
    prev_tables = new_layer_tables(problem, 1)
    layer_tables(problem, 0, 1, prev_tables, t0, 0.0)
    if problem.flight:  # the start's legs
        flight_set_tables(problem, 0, prev_tables)
    else:  # the start's power row
        cruise_set_tables(
            problem, 0, 0, drops, have_pickups, lb_epm_all, prev_tables, np.empty(nlev),
            np.zeros(TERMS),
        )  # fmt: skip
    completion = (drops, have_pickups, lb_epm_all)
    for k in range(1, n + 1):
        count = binom[n, k]
        tables = new_layer_tables(problem, count)
        if not layer_tables(problem, k, count, tables, t0, time_limit):
            ctr[STATUS] = STOPPED_BY_TIME
            break
        room = cap - ctr[USED]  # pages taken up only as labels are written
        runs = np.zeros(2 * count * k, dtype=np.int32)  # label runs per (set, member)
        cur = (np.empty((room, LIVE)), np.empty(room, dtype=np.int8), ctr[USED], runs)
        cand = run_layer(
            problem, k, binom, bounds, prev, prev_tables, cur, tables, trail, cand, best, ctr,
            completion, (t0, time_limit, max_labels),
        )  # fmt: skip
        if ctr[STATUS] != IMPROVED:
            break
        prev, prev_tables = cur, tables
    best_label = int(best[BEST_LABEL])
    order, nv, lvls = trace_plan(problem, best_label, trail)
    status = int(ctr[STATUS])
    if status == IMPROVED and best_label == -2:
        status = INCUMBENT_OPTIMAL
    m, s, e = int(best[BEST_M]), int(best[BEST_S]), best[BEST_E]
    return status, order, nv, lvls, m, s, e, int(ctr[USED]), int(ctr[CREATED])
