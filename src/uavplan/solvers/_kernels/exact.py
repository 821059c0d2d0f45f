"""Exact: label-setting dynamic programming over (visited set, last waypoint)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import (
    TERMS,
    set_mass,
)
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels.common import (
    CHECK_EVERY,
    KernelProblem,
    better,
    jit_inline,
    now,
    out_of_time,
    power_row,
)
from uavplan.solvers._kernels.exact_sets import (
    binomials,
    layer_tables,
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
    extend_cols,
    grow,
    pareto_keep,
)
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


@jit_inline
def extend_predecessors(
    dist_m: NDArray[np.float64],
    deadline_s: NDArray[np.float64],
    service_s: NDArray[np.float64],
    levels_ms: NDArray[np.float64],
    budget_wh: float,
    prev_pool: NDArray[np.float64],
    prev_miss: NDArray[np.int8],
    prev_start: NDArray[np.int32],
    prev_cnt: NDArray[np.int32],
    rp: int,
    pred_set: int,
    k: int,
    node: int,
    row: NDArray[np.float64],
    hover_w: float,
    lb_home_wh: float,
    cand: NDArray[np.float64],
) -> int:
    """Extend the labels of predecessor set ``pred_set`` (bitmask; rank ``rp`` in the layer
    before, of size ``k - 1``; one run per member, the last waypoint, in increasing order,
    at ``rp * (k - 1) + its position among the members``) to ``node`` at every level of
    ``row``; returns the candidate count."""
    n = dist_m.shape[0] - 1
    nc = 0
    if k == 1:  # the empty set: one run, the start at the depot
        sp, width, first_node = 1, 1, 0
    else:
        sp, width, first_node = pred_set, k - 1, 1
    p = 0
    for i in range(n):
        if not (sp >> i) & 1:
            continue
        c = prev_cnt[rp * width + p]
        a0 = prev_start[rp * width + p]
        p += 1
        if c > 0:
            here = first_node * (i + 1)
            nc = extend_cols(
                prev_pool[:, 0],
                prev_pool[:, 1],
                prev_miss,
                a0,
                a0 + c,
                row,
                levels_ms,
                dist_m[here, node],
                deadline_s[node],
                service_s[node],
                hover_w,
                lb_home_wh,
                budget_wh,
                cand,
                nc,
            )
    return nc


@jit_inline
def miss_bound_filter(
    dist_m: NDArray[np.float64],
    deadline_s: NDArray[np.float64],
    vtop: float,
    cand: NDArray[np.float64],
    nc: int,
    s: int,
    node: int,
    lb_home_wh: float,
    best_m: int,
    best_s: int,
    best_e: float,
) -> int:
    """Keep (moved to the front of ``cand``) the candidates at (visited set ``s``, ``node``)
    that may still beat the best: their misses plus the waypoints out of reach in time even
    directly at the top speed do not exceed the best's misses (and, with equal misses and no
    skips in the best, their energy bound is lower). Returns how many are kept."""
    n = dist_m.shape[0] - 1
    w = 0
    for c in range(nc):
        t2 = cand[c, T]
        mlb = int(cand[c, M])
        for q in range(n):
            if not (s >> q) & 1 and t2 + dist_m[node, q + 1] / vtop > deadline_s[q + 1]:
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
    j: int,
    pool: NDArray[np.float64],
    miss: NDArray[np.int8],
    base: int,
    prev_base: int,
    trail_par: NDArray[np.int32],
    trail_lvl: NDArray[np.int8],
    trail_node: NDArray[np.int8],
    used: int,
) -> int:
    """Append the kept candidates at waypoint ``j`` to the layer's pool (whose first row is
    trail entry ``base``) and to the trail; returns the trail entries used."""
    for x in keep:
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
    a0: int,
    a1: int,
    base: int,
    e_home: float,
    skipped: int,
    budget_wh: float,
    best_m: int,
    best_s: int,
    best_e: float,
    best_label: int,
) -> tuple[int, int, float, int]:
    """Fly the labels ``pool[a0:a1]`` home (``e_home`` Wh) and keep the best closed plan
    within the budget: returns the best (misses, skipped, energy Wh, trail entry)."""
    for a in range(a0, a1):
        e_tot = pool[a, 1] + e_home
        m = int(miss[a]) + skipped
        if e_tot <= budget_wh + ENERGY_TOL_WH and better(m, skipped, e_tot, best_m, best_s, best_e):
            best_m = m
            best_s = skipped
            best_e = e_tot
            best_label = base + a
    return best_m, best_s, best_e, best_label


@jit
def trace_plan(
    problem: KernelProblem,
    best_label: int,
    trail_par: NDArray[np.int32],
    trail_lvl: NDArray[np.int8],
    trail_node: NDArray[np.int8],
) -> tuple[NDArray[np.int64], int, NDArray[np.int64]]:
    """The order, visited count and levels per leg (the way home at least energy) of trail
    entry ``best_label`` (-1: fly nowhere, home at once; -2: none, the incumbent stands)."""
    power_kind = problem.power_kind
    power_params = problem.power_params
    dist_m = problem.dist_m
    payload_kg = problem.payload_kg
    levels_ms = problem.levels_ms
    max_takeoff_kg = problem.max_takeoff_kg
    takeoff_kg = problem.takeoff_kg
    n = dist_m.shape[0] - 1
    row = np.empty(levels_ms.size)
    acc = np.zeros(TERMS)
    order = np.zeros(n, dtype=np.int64)
    lvls = np.zeros(n + 1, dtype=np.int64)
    nv = 0
    if best_label > 0:
        nv = trail_back(trail_par, trail_lvl, trail_node, best_label, order, lvls)
        sfin = 0
        for d in range(nv):
            sfin |= 1 << order[d]
        lvls[nv] = power_row(
            power_kind,
            power_params,
            set_mass(takeoff_kg, payload_kg, sfin, acc),
            levels_ms,
            max_takeoff_kg,
            row,
            False,
        )
    elif best_label == -1:
        home_level = power_row(
            power_kind,
            power_params,
            takeoff_kg,
            levels_ms,
            max_takeoff_kg,
            row,
            False,
        )
        lvls[0] = max(home_level, 0)
    return order, nv, lvls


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

    The visited sets are handled layer by layer (by size), so that only two layers' tables
    are held at a time (:func:`layer_tables`): for the sets of the layer before (the
    predecessors), where their labels start in that layer's pool and how many there are per
    last waypoint, and their carried mass; for the current layer, the same plus the way home
    and the energy bound. Each predecessor set extends its labels to every waypoint it has
    not visited (:func:`extend_predecessors`, :func:`miss_bound_filter`,
    :func:`~.labels.pareto_keep`, :func:`store_labels`, :func:`close_labels`). Only the
    two layers' labels are kept whole (misses, time, energy); every label stored leaves a
    trail entry (parent entry, leg level, waypoint: 6 bytes) from which the best plan is
    traced back (:func:`trace_plan`).

    Returns (status, order, visited count, levels per leg, misses, skipped, energy Wh,
    labels stored, labels created). Status: :data:`IMPROVED`,
    :data:`INCUMBENT_OPTIMAL`, :data:`STOPPED_BY_TIME` or :data:`STOPPED_BY_LABELS`; when
    stopped, the plan returned (if any) is the best found.
    """
    power_kind = problem.power_kind
    power_params = problem.power_params
    dist_m = problem.dist_m
    levels_ms = problem.levels_ms
    max_takeoff_kg = problem.max_takeoff_kg
    takeoff_kg = problem.takeoff_kg
    budget_wh = problem.budget_wh
    deadline_s = problem.deadline_s
    service_s = problem.service_s
    t0 = now()
    n = dist_m.shape[0] - 1
    nlev = levels_ms.size
    vtop = levels_ms[nlev - 1]
    binom = binomials(n)
    row = np.empty(nlev)
    drops, have_pickups, lb_epm_all = completion_bound(problem)
    # room for every label allowed: memory pages are only taken up as entries are written
    cap = max(max_labels, 1) + 1
    trail_par = np.empty(cap, dtype=np.int32)
    trail_lvl = np.empty(cap, dtype=np.int8)
    trail_node = np.empty(cap, dtype=np.int8)
    trail_par[0], trail_lvl[0], trail_node[0] = -1, 0, -1
    used = 1  # trail entries
    cand = np.empty((4 * nlev, NCOL))
    created = 0
    best_m, best_s, best_e = ub_m, ub_s, ub_e
    best_label = -2  # -2: the incumbent stands; -1: fly nowhere; > 0: a trail entry
    if better(n, n, 0.0, best_m, best_s, best_e):
        best_m, best_s, best_e, best_label = n, n, 0.0, -1
    status = IMPROVED
    work = 0
    next_check = CHECK_EVERY
    # layer 0: the empty set, whose one label (the start, trail entry 0) is at the depot
    prev_pool = np.zeros((1, LIVE))
    prev_miss = np.zeros(1, dtype=np.int8)
    prev_base = 0  # trail entry of the layer pool's first row
    prev_mass = np.full(1, takeoff_kg)
    prev_start = np.zeros(1, dtype=np.int32)
    prev_cnt = np.ones(1, dtype=np.int32)
    for k in range(1, n + 1):
        count = binom[n, k]
        mass = np.empty(count)
        ret_p = np.empty(count)
        ret_v = np.empty(count)
        lb_epm = np.empty(count)
        if not layer_tables(
            problem,
            k,
            count,
            drops,
            have_pickups,
            lb_epm_all,
            mass,
            ret_p,
            ret_v,
            lb_epm,
            t0,
            time_limit,
        ):
            status = STOPPED_BY_TIME
            break
        # label runs per (set, member), at rank * k + the member's position in the set
        start = np.zeros(count * k, dtype=np.int32)
        cnt = np.zeros(count * k, dtype=np.int32)
        pool = np.empty((cap - used, LIVE))  # pages taken up only as labels are written
        miss = np.empty(cap - used, dtype=np.int8)
        base = used
        skipped = n - k
        sp = (1 << (k - 1)) - 1
        for rp in range(binom[n, k - 1]):
            if rp > 0:
                sp = next_subset(sp)
            npred = 0
            width = max(k - 1, 1)
            for i in range(width):
                npred += prev_cnt[rp * width + i]
            work += 1
            if work >= next_check:
                next_check = work + CHECK_EVERY
                if out_of_time(t0, time_limit):
                    status = STOPPED_BY_TIME
                    break
            if npred == 0:
                continue
            mp = prev_mass[rp]
            power_row(
                power_kind,
                power_params,
                mp,
                levels_ms,
                max_takeoff_kg,
                row,
                True,
            )
            ph = power_at(power_kind, power_params, mp, 0.0)
            below = 0  # members of sp below j: j's position in s
            for j in range(n):
                if (sp >> j) & 1:
                    below += 1
                    continue
                s = sp | (1 << j)
                rs = subset_rank(s, binom)
                node = j + 1
                lbhome = dist_m[node, 0] * lb_epm[rs] / 3600.0
                cand = grow(cand, 0, npred * nlev)
                nc = extend_predecessors(
                    dist_m,
                    deadline_s,
                    service_s,
                    levels_ms,
                    budget_wh,
                    prev_pool,
                    prev_miss,
                    prev_start,
                    prev_cnt,
                    rp,
                    sp,
                    k,
                    node,
                    row,
                    ph,
                    lbhome,
                    cand,
                )
                created += nc
                work += nc
                w = miss_bound_filter(
                    dist_m, deadline_s, vtop, cand, nc, s, node, lbhome, best_m, best_s, best_e
                )
                if w == 0:
                    continue
                keep = pareto_keep(cand, w, n)
                if used + keep.size > max_labels:
                    status = STOPPED_BY_LABELS
                    break
                first = used - base
                used = store_labels(
                    cand,
                    keep,
                    j,
                    pool,
                    miss,
                    base,
                    prev_base,
                    trail_par,
                    trail_lvl,
                    trail_node,
                    used,
                )
                start[rs * k + below] = first
                cnt[rs * k + below] = keep.size
                e_home = ret_p[rs] * dist_m[node, 0] / ret_v[rs] / 3600.0
                best_m, best_s, best_e, best_label = close_labels(
                    pool,
                    miss,
                    first,
                    used - base,
                    base,
                    e_home,
                    skipped,
                    budget_wh,
                    best_m,
                    best_s,
                    best_e,
                    best_label,
                )
            if status != IMPROVED:
                break
        if status != IMPROVED:
            break
        prev_pool, prev_miss, prev_base, prev_mass = pool, miss, base, mass
        prev_start, prev_cnt = start, cnt
    order, nv, lvls = trace_plan(problem, best_label, trail_par, trail_lvl, trail_node)
    if status == IMPROVED and best_label == -2:
        status = INCUMBENT_OPTIMAL
    return status, order, nv, lvls, best_m, best_s, best_e, used, created
