"""The exact DP's steps on one visited set: its legs per level, extending its labels to a
waypoint, the miss-bound filter, storing the Pareto-optimal labels and closing them home."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.solvers._kernels.common import (
    INF,
    KernelProblem,
    better,
    jit_inline,
)
from uavplan.solvers._kernels.exact_sets import (
    LayerTables,
    subset_rank,
)
from uavplan.solvers._kernels.labels import (
    LVL,
    PAR,
    E,
    M,
    T,
    cheapest_leg,
    extend_legs,
    grow,
    pareto_front,
)
from uavplan.solvers._kernels.legs import landing_wh, leg_wh_parts, stop_wh
from uavplan.tolerances import ENERGY_TIE_WH, ENERGY_TOL_WH

IMPROVED = 0
"""Exact kernel status: proven optimal, better than the incumbent."""
INCUMBENT_OPTIMAL = 1
"""Exact kernel status: proven optimal, and the incumbent is the optimum."""
STOPPED_BY_TIME = 2
"""Exact kernel status: stopped by the time limit (the plan is the best found)."""
STOPPED_BY_LABELS = 3
"""Exact kernel status: stopped by the label limit (the plan is the best found)."""

LIVE = 2
"""Columns of a layer's live labels in the exact DP: (time s, energy Wh); their misses are
held apart, one byte each."""
Layer = tuple[NDArray[np.float64], NDArray[np.int8], int, NDArray[np.int32]]
"""A layer's labels: (time s, energy Wh) rows, misses, the trail entry of the first row,
and per (set, member) where its run starts and how many labels it holds, at
``2 (rank * size + the member's position in the set)`` and the entry after."""
Trail = tuple[NDArray[np.int32], NDArray[np.int8], NDArray[np.int8]]
"""Every stored label's parent entry, leg level and waypoint (:func:`~.exact_sets.trail_back`)."""

# Indices into the run's counters (an int64 array).
USED, CREATED, WORK, NEXT_CHECK, STATUS, BASE, PREV_BASE = 0, 1, 2, 3, 4, 5, 6
# Indices into the best plan so far (a float64 array; misses, skips and entry are integers).
BEST_M, BEST_S, BEST_E, BEST_LABEL = 0, 1, 2, 3


@jit_inline
def cruise_leg_row(
    row: NDArray[np.float64],
    levels_ms: NDArray[np.float64],
    length_m: float,
    out: NDArray[np.float64],
) -> None:
    """Cruise timing: ``out[k]`` = a leg's energy (Wh) at each level of finite power ``row[k]``
    (W), inf elsewhere: :func:`~.legs.leg_wh`'s arithmetic, without the problem (which the
    hot loops do not pass: each array it holds would be counted in and out per call)."""
    for k in range(row.size):
        pw = row[k]
        out[k] = INF if pw == INF else pw * length_m / levels_ms[k] / 3600.0


@jit
def flight_set_legs(
    problem: KernelProblem,
    binom: NDArray[np.int64],
    k: int,
    sp: int,
    live: int,
    mass_p: float,
    row: NDArray[np.float64],
    parts: tuple[float, NDArray[np.float64], NDArray[np.float64]],
    tables: LayerTables,
    leg_e: NDArray[np.float64],
    state: NDArray[np.float64],
    leg_parts: NDArray[np.float64],
) -> None:
    """Flight timing, for predecessor set ``sp`` (size ``k - 1``, carried mass ``mass_p``
    kg, power row ``row`` W, ``parts`` = its hover power W, ramps J and peak powers W per
    level; ``leg_parts`` the legs' mass-free parts, :func:`~.legs.leg_parts`):
    ``leg_e[i, j, level]`` the energy (Wh) of each leg from a member ``i`` whose run
    holds labels (bitmask ``live``; or the depot) to an unvisited waypoint ``j``, and per
    unvisited ``j`` in ``state[j]``: the stop's energy, the way home's cheapest leg and the
    landing (Wh) of the set ``sp + j``."""
    hover, ramp_j, peak_w = parts
    mass, ret_p, _, _, ramp, peak = tables
    size = problem.dist_m.shape[0]
    for j in range(1, size):
        if (sp >> (j - 1)) & 1:
            continue
        for i in range(size):
            if (i == 0 and k == 1) or (i > 0 and (live >> (i - 1)) & 1):
                for lv in range(row.size):
                    leg_e[i, j, lv] = INF
                    if row[lv] != INF:
                        leg_e[i, j, lv] = leg_wh_parts(
                            problem, leg_parts, (i, j), mass_p, lv, hover, ramp_j, peak_w
                        )
        rs = subset_rank(sp | (1 << (j - 1)), binom)
        m = mass[rs]
        state[j, 0] = stop_wh(problem, j, mass_p, m)
        home = problem.dist_m[j, 0]
        state[j, 1] = cheapest_leg(problem, m, home, ramp[rs], ret_p[rs], ramp[rs], peak[rs])[0]
        state[j, 2] = landing_wh(problem, m)


@jit_inline
def extend_runs(
    flight: bool,
    dist_m: NDArray[np.float64],
    levels_ms: NDArray[np.float64],
    bounds: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    prev: tuple[NDArray[np.float64], NDArray[np.int8], NDArray[np.int32]],
    at: tuple[int, int, int, int],
    row: NDArray[np.float64],
    stop: tuple[float, float, float],
    lb_home_wh: float,
    budget_wh: float,
    leg_e: NDArray[np.float64],
    cand: NDArray[np.float64],
) -> int:
    """Extend the labels of the predecessor set ``at`` = (rank rp, bitmask sp, size k, node)
    to ``node``: one run per member (the last waypoint) in increasing order, at
    ``rp * (k - 1) + its position``, or the start for k = 1. ``bounds`` = (arrival and ready
    times per leg and level, s; the flight legs' energies, Wh, :func:`flight_set_legs`);
    ``prev`` = the layer before's (time, energy) rows, misses and runs; ``stop`` = (deadline
    s, stop energy Wh, hold s). Returns the candidate count."""
    arrive, ready, flight_legs = bounds
    pool, miss, runs = prev
    rp, pred_set, k, node = at
    if k == 1:  # the empty set: one run, the start at the depot
        sp, width, first_node = 1, 1, 0
    else:
        sp, width, first_node = pred_set, k - 1, 1
    nc = 0
    p = 0
    for i in range(dist_m.shape[0] - 1):
        if not (sp >> i) & 1:
            continue
        x = 2 * (rp * width + p)
        a0 = runs[x]
        c = runs[x + 1]
        p += 1
        if c > 0:
            here = first_node * (i + 1)
            if flight:
                for lv in range(leg_e.size):
                    leg_e[lv] = flight_legs[here, node, lv]
            else:
                cruise_leg_row(row, levels_ms, dist_m[here, node], leg_e)
            nc = extend_legs(
                pool, 0, 1, miss, a0, a0 + c, arrive, ready, (here, node), leg_e, stop,
                lb_home_wh, budget_wh, cand, nc,
            )  # fmt: skip
    return nc


@jit_inline
def miss_bound_filter(
    soon: NDArray[np.float64],
    deadline_s: NDArray[np.float64],
    cand: NDArray[np.float64],
    nc: int,
    s: int,
    node: int,
    lb_home_wh: float,
    best: NDArray[np.float64],
) -> int:
    """Keep (moved to the front of ``cand``) the candidates at (visited set ``s``, ``node``)
    that may still beat the best: their misses plus the waypoints out of reach in time even
    at the soonest arrival (``soon``, :func:`soonest_arrival_s`) do not exceed the best's
    misses (and, with equal misses and no skips in the best, their energy bound is lower).
    Returns how many are kept."""
    n = soon.shape[0] - 1
    best_m = int(best[BEST_M])
    best_s = int(best[BEST_S])
    best_e = best[BEST_E]
    w = 0
    for c in range(nc):
        t2 = cand[c, T]
        mlb = int(cand[c, M])
        for q in range(n):
            if not (s >> q) & 1 and t2 + soon[node, q + 1] > deadline_s[q + 1]:
                mlb += 1
        if mlb > best_m:
            continue
        if mlb == best_m and best_s == 0 and cand[c, E] + lb_home_wh >= best_e - ENERGY_TIE_WH:
            continue
        if w != c:
            cand[w, :] = cand[c, :]
        w += 1
    return w


@jit_inline
def store_labels(
    cand: NDArray[np.float64],
    keep: NDArray[np.int64],
    nk: int,
    j: int,
    pool: NDArray[np.float64],
    miss: NDArray[np.int8],
    bases: tuple[int, int],
    trail: Trail,
    used: int,
) -> int:
    """Append the kept candidates ``keep[:nk]`` at waypoint ``j`` to the layer's pool and
    misses and to the trail; ``bases`` = the trail entries of the first rows of this layer's
    pool and of the layer before's. Returns the trail entries used."""
    base, prev_base = bases
    trail_par, trail_lvl, trail_node = trail
    for a in range(nk):
        x = keep[a]
        pool[used - base, 0] = cand[x, T]
        pool[used - base, 1] = cand[x, E]
        miss[used - base] = int(cand[x, M])
        trail_par[used] = prev_base + int(cand[x, PAR])
        trail_lvl[used] = int(cand[x, LVL])
        trail_node[used] = j
        used += 1
    return used


@jit_inline
def close_labels(
    pool: NDArray[np.float64],
    miss: NDArray[np.int8],
    span: tuple[int, int, int],
    home: tuple[float, float],
    skipped: int,
    budget_wh: float,
    best: NDArray[np.float64],
) -> None:
    """Fly the labels ``a0 <= a < a1`` of the layer's pool (``span`` = (a0, a1, the trail
    entry of row 0)) home (``home`` = the leg's energy, then the landing's, Wh) and keep in
    ``best`` the best closed plan within the budget."""
    a0, a1, base = span
    e_home, land = home
    best_m, best_s, best_e = int(best[BEST_M]), int(best[BEST_S]), best[BEST_E]
    found = -1
    for a in range(a0, a1):
        e_tot = (pool[a, 1] + e_home) + land
        m = int(miss[a]) + skipped
        if e_tot <= budget_wh + ENERGY_TOL_WH and better(m, skipped, e_tot, best_m, best_s, best_e):
            best_m, best_s, best_e = m, skipped, e_tot
            found = base + a
    if found >= 0:
        best[BEST_M], best[BEST_S], best[BEST_E], best[BEST_LABEL] = best_m, best_s, best_e, found


@jit_inline
def extend_to_node(
    dist_m: NDArray[np.float64],
    levels_ms: NDArray[np.float64],
    soon: NDArray[np.float64],
    deadline_s: NDArray[np.float64],
    legs: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    prev: tuple[NDArray[np.float64], NDArray[np.int8], NDArray[np.int32]],
    cur: tuple[NDArray[np.float64], NDArray[np.int8], NDArray[np.int32]],
    trail: Trail,
    at: tuple[int, int, int, int, int, int, int, int],
    energy: tuple[float, float, float, float, float, float],
    flight: bool,
    row: NDArray[np.float64],
    leg_e: NDArray[np.float64],
    work: tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]],
    best: NDArray[np.float64],
    ctr: NDArray[np.int64],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The state ``at`` = (predecessor rank and set, set size k, waypoint j, j's position in
    the set, the set's rank, the predecessor's label count, the label cap), ``energy`` =
    (stop Wh, hold s, bound home Wh, way home Wh, landing Wh, budget Wh): extend the
    predecessor's labels to it (:func:`extend_runs`), filter them (:func:`miss_bound_filter`,
    :func:`~.labels.pareto_keep`), store the survivors (:func:`store_labels`, ``ctr`` holds
    the trail entry of each layer's row 0 at ``USED + 5`` and ``USED + 6``) and close them
    (:func:`close_labels`). ``work`` = (the candidates, two rows of scratch indices, one
    value per miss count); returns the first two (grown if needed)."""
    rp, sp, k, j, below, rs, npred, max_labels = at
    cand, idx, least = work
    stop_e, hold, lbhome, e_home, land, budget_wh = energy
    n = dist_m.shape[0] - 1
    node = j + 1
    cand = grow(cand, 0, npred * levels_ms.size)
    if idx.shape[1] < cand.shape[0]:
        idx = np.empty((2, cand.shape[0]), dtype=np.int64)
    stop = (deadline_s[node], stop_e, hold)
    nc = extend_runs(
        flight, dist_m, levels_ms, legs, prev, (rp, sp, k, node), row, stop, lbhome, budget_wh,
        leg_e, cand,
    )  # fmt: skip
    ctr[CREATED] += nc
    ctr[WORK] += nc
    w = miss_bound_filter(soon, deadline_s, cand, nc, sp | (1 << j), node, lbhome, best)
    if w == 0:
        return cand, idx
    nk = pareto_front(cand, w, n, idx[0], least, idx[1])
    used = ctr[USED]
    if used + nk > max_labels:
        ctr[STATUS] = STOPPED_BY_LABELS
        return cand, idx
    pool, miss, runs = cur
    base = ctr[BASE]
    first = used - base
    used = store_labels(cand, idx[1], nk, j, pool, miss, (base, ctr[PREV_BASE]), trail, used)
    ctr[USED] = used
    x = 2 * (rs * k + below)
    runs[x] = first
    runs[x + 1] = nk
    close_labels(pool, miss, (first, used - base, base), (e_home, land), n - k, budget_wh, best)
    return cand, idx


@jit_inline
def extend_from_set(
    dist_m: NDArray[np.float64],
    levels_ms: NDArray[np.float64],
    nodes: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    soon: NDArray[np.float64],
    binom: NDArray[np.int64],
    legs: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    prev: tuple[NDArray[np.float64], NDArray[np.int8], NDArray[np.int32]],
    cur: tuple[NDArray[np.float64], NDArray[np.int8], NDArray[np.int32]],
    tab: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    flight_state: tuple[NDArray[np.float64], NDArray[np.float64]],
    trail: Trail,
    at: tuple[int, int, int, int, int, float, float, float],
    flight: bool,
    scratch: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    cand: tuple[NDArray[np.float64], NDArray[np.int64]],
    best: NDArray[np.float64],
    ctr: NDArray[np.int64],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Extend the labels of a predecessor set (``at`` = its rank and bitmask, its size + 1
    = k, its label count, the label cap, its hover power W, the budget Wh) to every
    waypoint it has not visited (:func:`extend_to_node`), with per state the stop's energy
    and the ways home: ``nodes`` = (deadline s, hold s, service s) per node, ``tab`` = (way
    home power W, speed m/s, bound's rate J/m) per set of the layer (cruise timing);
    ``flight_state`` = (bound home per node, :func:`flight_home_bound_wh`; per waypoint the
    stop's, way home's and landing's energy Wh, :func:`flight_set_legs`); ``scratch`` = a
    power row, a leg row, one value per miss count. Returns ``cand`` (the candidates and
    scratch indices, grown if needed)."""
    rp, sp, k, npred, max_labels, hover, budget_wh, _ = at
    deadline_s, hold_s, service_s = nodes
    ret_p, ret_v, lb_epm = tab
    lb_flight, state = flight_state
    row, leg_e, least = scratch
    rows, idx = cand
    below = 0  # members of sp below j: j's position in its set
    for j in range(dist_m.shape[0] - 1):
        if (sp >> j) & 1:
            below += 1
            continue
        rs = subset_rank(sp | (1 << j), binom)
        node = j + 1
        length = dist_m[node, 0]
        if flight:
            energy = (state[node, 0], hold_s[node], lb_flight[node], state[node, 1], state[node, 2])
        else:
            sv = service_s[node]
            stop_e = hover * sv / 3600.0 if sv > 0 else 0.0
            lbhome = length * lb_epm[rs] / 3600.0
            energy = (stop_e, hold_s[node], lbhome, ret_p[rs] * length / ret_v[rs] / 3600.0, 0.0)
        rows, idx = extend_to_node(
            dist_m, levels_ms, soon, deadline_s, legs, prev, cur, trail,
            (rp, sp, k, j, below, rs, npred, max_labels), (*energy, budget_wh), flight, row,
            leg_e, (rows, idx, least), best, ctr,
        )  # fmt: skip
        if ctr[STATUS] != IMPROVED:
            break
    return rows, idx


@jit_inline
def predecessor_runs(runs: NDArray[np.int32], rp: int, sp: int, k: int, n: int) -> tuple[int, int]:
    """The label count of predecessor set ``sp`` (rank ``rp``, size ``k - 1``) and the
    bitmask of its members whose run holds labels."""
    if k == 1:
        return int(runs[1]), 0
    npred = 0
    live = 0
    p = 0
    for i in range(n):
        if (sp >> i) & 1:
            c = runs[2 * (rp * (k - 1) + p) + 1]
            npred += c
            if c > 0:
                live |= 1 << i
            p += 1
    return npred, live
