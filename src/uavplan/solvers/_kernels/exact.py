"""Exact: label-setting dynamic programming over (visited set, last waypoint), with legs and
stops timed and costed under the problem's timing (:mod:`uavplan.solvers._kernels.legs`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import TERMS, set_mass
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels.common import (
    CHECK_EVERY,
    INF,
    KernelProblem,
    better,
    jit_inline,
    now,
    out_of_time,
    power_row,
)
from uavplan.solvers._kernels.exact_sets import (
    LayerTables,
    binomials,
    fill_set_tables,
    flight_set_tables,
    layer_tables,
    new_layer_tables,
    next_subset,
    subset_rank,
    trail_back,
)
from uavplan.solvers._kernels.labels import (
    LVL,
    NCOL,
    PAR,
    E,
    M,
    T,
    cheapest_leg,
    extend_legs,
    fly_nowhere,
    grow,
    leg_times,
    pareto_front,
)
from uavplan.solvers._kernels.legs import flight_row, landing_wh, leg_wh_cached, stop_wh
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
BOUND_SLACK = 1e-9
"""Relative (energy) and absolute (s) amount the flight-timing bounds are lowered by, so
that a sum rounded in another order never cuts a plan the evaluator accepts."""

# Indices into the run's counters (an int64 array).
USED, CREATED, WORK, NEXT_CHECK, STATUS, BASE, PREV_BASE = 0, 1, 2, 3, 4, 5, 6
# Indices into the best plan so far (a float64 array; misses, skips and entry are integers).
BEST_M, BEST_S, BEST_E, BEST_LABEL = 0, 1, 2, 3

Layer = tuple[NDArray[np.float64], NDArray[np.int8], int, NDArray[np.int32]]
"""A layer's labels: (time s, energy Wh) rows, misses, the trail entry of the first row,
and per (set, member) where its run starts and how many labels it holds, at
``2 (rank * size + the member's position in the set)`` and the entry after."""
Trail = tuple[NDArray[np.int32], NDArray[np.int8], NDArray[np.int8]]
"""Every stored label's parent entry, leg level and waypoint (:func:`~.exact_sets.trail_back`)."""
Bounds = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]
"""Per run: the legs' arrival and ready times per level (s, (n + 1) x (n + 1) x levels;
:func:`~.labels.leg_times`), the soonest arrival (s, :func:`soonest_arrival_s`) and the
flight-timing energy bound home per node (Wh, :func:`flight_home_bound_wh`)."""


@jit
def completion_bound(problem: KernelProblem) -> tuple[int, bool, float]:
    """The bitmask of the waypoints that drop a parcel, whether any picks one up, and the
    least energy per metre (J/m) at the lightest mass any flight can reach (every parcel
    dropped, no pickup): the energy bound's rate when there are no pickups."""
    power_kind = problem.power_kind
    power_params = problem.power_params
    dist_m = problem.dist_m
    payload_kg = problem.payload_kg
    levels_ms = problem.levels_ms
    max_takeoff_kg = problem.max_takeoff_kg
    takeoff_kg = problem.takeoff_kg
    n = dist_m.shape[0] - 1
    drops = 0
    have_pickups = False
    for j in range(1, n + 1):
        if payload_kg[j] > 0:
            drops |= 1 << (j - 1)
        if payload_kg[j] < 0:
            have_pickups = True
    row = np.empty(levels_ms.size)
    acc = np.zeros(TERMS)
    bound_level = power_row(
        power_kind,
        power_params,
        set_mass(takeoff_kg, payload_kg, drops, acc),
        levels_ms,
        max_takeoff_kg,
        row,
        False,
    )
    lb_epm_all = row[bound_level] / levels_ms[bound_level] if bound_level >= 0 else 0.0
    return drops, have_pickups, lb_epm_all


@jit
def soonest_arrival_s(
    problem: KernelProblem, arrive: NDArray[np.float64], ready: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Per node ``i`` and node ``q``: a lower bound on the time (s) from a departure at ``i``
    to the arrival at waypoint ``q`` in any completion. Under cruise timing ``l_iq / v_top``
    (the triangle inequality); under flight timing the least, over the direct leg and every
    path through other waypoints, of the legs' least ready times and the stops' holds, then
    the last leg's least arrival, at any level: it assumes only that no time is negative."""
    size = problem.dist_m.shape[0]
    soon = np.empty((size, size))
    if not problem.flight:
        vtop = problem.levels_ms[problem.levels_ms.size - 1]
        for i in range(size):
            for q in range(size):
                soon[i, q] = problem.dist_m[i, q] / vtop
        return soon
    direct = np.empty((size, size))
    hop = np.full((size, size), INF)  # from a departure at i to the departure at waypoint r
    for i in range(size):
        for q in range(size):
            direct[i, q] = arrive[i, q].min()
            if q > 0 and q != i:
                hop[i, q] = ready[i, q].min() + problem.hold_s[q]
    for r in range(1, size):  # Floyd and Warshall, through the waypoints
        for i in range(size):
            for q in range(1, size):
                hop[i, q] = min(hop[i, q], hop[i, r] + hop[r, q])
    for i in range(size):
        for q in range(size):
            best = direct[i, q]
            for r in range(1, size):
                if r not in (q, i):
                    best = min(best, hop[i, r] + direct[r, q] - BOUND_SLACK)
            soon[i, q] = best
    return soon


@jit
def flight_home_bound_wh(problem: KernelProblem, lightest_kg: float) -> NDArray[np.float64]:
    """Per node, under flight timing: a lower bound on the energy (Wh) from a departure there
    to touchdown, over the direct leg home and every path through waypoints, each leg at its
    cheapest level at the lightest mass any flight reaches (``lightest_kg``: power grows with
    mass), plus the landing at that mass, lowered by :data:`BOUND_SLACK`. Zeros under cruise
    timing (its bound is per set, :func:`~.exact_sets.layer_tables`)."""
    size = problem.dist_m.shape[0]
    lb = np.zeros(size)
    if not problem.flight:
        return lb
    nlev = problem.levels_ms.size
    row = np.empty(nlev)
    ramp = np.empty(nlev)
    peak = np.empty(nlev)
    power_row(
        problem.power_kind,
        problem.power_params,
        lightest_kg,
        problem.levels_ms,
        problem.max_takeoff_kg,
        row,
        False,
    )
    hover = flight_row(problem, lightest_kg, ramp, peak)
    w = np.empty((size, size))
    for i in range(size):
        for r in range(size):
            w[i, r] = cheapest_leg(
                problem, lightest_kg, problem.dist_m[i, r], row, hover, ramp, peak
            )[0]
    home = w[:, 0].copy()
    for _ in range(size):  # Bellman and Ford: paths home through the waypoints
        for i in range(1, size):
            for r in range(1, size):
                if r != i:
                    home[i] = min(home[i], w[i, r] + home[r])
    land = landing_wh(problem, lightest_kg)
    for i in range(size):
        lb[i] = (home[i] + land) * (1.0 - BOUND_SLACK) if home[i] < INF else 0.0
    return lb


@jit
def run_bounds(problem: KernelProblem, drops: int) -> Bounds:
    """The run's :data:`Bounds`; ``drops`` is the bitmask of the waypoints that drop a parcel
    (the lightest mass: all of them dropped, no pickup)."""
    arrive, ready = leg_times(problem)
    soon = soonest_arrival_s(problem, arrive, ready)
    acc = np.zeros(TERMS)
    lightest = set_mass(problem.takeoff_kg, problem.payload_kg, drops, acc)
    return arrive, ready, soon, flight_home_bound_wh(problem, lightest)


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
) -> None:
    """Flight timing, for predecessor set ``sp`` (size ``k - 1``, carried mass ``mass_p``
    kg, power row ``row`` W, ``parts`` = its hover power W, ramps J and peak powers W per
    level): ``leg_e[i, j, level]`` the energy (Wh) of each leg from a member ``i`` whose run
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
                        leg_e[i, j, lv] = leg_wh_cached(
                            problem,
                            mass_p,
                            problem.dist_m[i, j],
                            lv,
                            row[lv],
                            hover,
                            ramp_j,
                            peak_w,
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
        fill_set_tables(problem, binom, sp, completion, tables)
        mass_p = p_mass[rp]
        power_row(
            problem.power_kind, problem.power_params, mass_p, problem.levels_ms,
            problem.max_takeoff_kg, row, not flight,  # flight: energy is not proportional to l
        )  # fmt: skip
        hover = power_at(problem.power_kind, problem.power_params, mass_p, 0.0)
        if flight:
            parts = (hover, p_ramp[rp], p_peak[rp])
            flight_set_legs(
                problem, binom, k, sp, live, mass_p, row, parts, tables, flight_legs, state
            )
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
