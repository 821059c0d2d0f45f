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
    INF,
    better,
    now,
    out_of_time,
    power_row,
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
def trail_back(
    par: NDArray[np.int32],
    lvl: NDArray[np.int8],
    node: NDArray[np.int8],
    g: int,
    order: NDArray[np.int64],
    lvls: NDArray[np.int64],
) -> int:
    """Fill ``order`` and ``lvls`` with the waypoints and leg levels that led to trail entry
    ``g`` (entry 0 is the start); returns how many waypoints."""
    nv = 0
    x = g
    while x > 0:
        nv += 1
        x = par[x]
    x = g
    for d in range(nv - 1, -1, -1):
        order[d] = node[x]
        lvls[d] = lvl[x]
        x = par[x]
    return nv


@jit
def binomials(n: int) -> NDArray[np.int64]:
    """Table ``c[a, b]`` = C(a, b) for 0 <= a, b <= n + 1 (0 when b > a)."""
    c = np.zeros((n + 2, n + 2), dtype=np.int64)
    for a in range(n + 2):
        c[a, 0] = 1
        for b in range(1, a + 1):
            c[a, b] = c[a - 1, b - 1] + c[a - 1, b]
    return c


@jit
def next_subset(s: int) -> int:
    """The next larger bitmask with as many bits set as ``s`` > 0 (Gosper's hack)."""
    low = s & -s
    r = s + low
    return (((r ^ s) >> 2) // low) | r


@jit
def subset_rank(s: int, binom: NDArray[np.int64]) -> int:
    """Position of bitmask ``s`` among the bitmasks with as many bits, in increasing order
    (its rank in the combinatorial number system)."""
    r = 0
    i = 1
    b = 0
    x = s
    while x:
        if x & 1:
            r += binom[b, i]
            i += 1
        x >>= 1
        b += 1
    return r


@jit
def layer_tables(
    kind: int,
    p: NDArray[np.float64],
    pay: NDArray[np.float64],
    levels: NDArray[np.float64],
    mtom: float,
    m0: float,
    n: int,
    k: int,
    count: int,
    drops: int,
    have_pickups: bool,
    lb_epm_all: float,
    mass: NDArray[np.float64],
    ret_p: NDArray[np.float64],
    ret_v: NDArray[np.float64],
    lb_epm: NDArray[np.float64],
    t0: float,
    time_limit: float,
) -> bool:
    """Fill, for each of the ``count`` visited sets of size ``k`` (by rank): the carried
    mass (kg), the power (W) and speed (m/s) of the least-energy way home, and the least
    energy per metre (J/m) at the lightest mass any completion can reach (every parcel of the
    bitmask ``drops`` dropped, no further pickup). Returns False if the time ran out."""
    row = np.empty(levels.size)
    acc = np.zeros(TERMS)
    s = (1 << k) - 1
    for r in range(count):
        if (r & 127) == 127 and out_of_time(t0, time_limit):
            return False
        mass[r] = set_mass(m0, pay, s, acc)
        kr = power_row(kind, p, mass[r], levels, mtom, row, True)
        ret_p[r] = row[kr] if kr >= 0 else INF
        ret_v[r] = levels[kr] if kr >= 0 else 1.0
        if have_pickups:
            kb = power_row(kind, p, set_mass(m0, pay, s | drops, acc), levels, mtom, row, False)
            lb_epm[r] = row[kb] / levels[kb] if kb >= 0 else 0.0
        else:
            lb_epm[r] = lb_epm_all
        if r + 1 < count:
            s = next_subset(s)
    return True


@jit
def exact_kernel(
    kind: int,
    p: NDArray[np.float64],
    dist: NDArray[np.float64],
    pay: NDArray[np.float64],
    dl: NDArray[np.float64],
    sv: NDArray[np.float64],
    levels: NDArray[np.float64],
    mtom: float,
    m0: float,
    budget: float,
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
    are held at a time: for the sets of the layer before (the predecessors), where their
    labels start in that layer's pool and how many there are per last waypoint, and their
    carried mass; for the current layer, the same plus the way home and the energy bound.
    Each predecessor set extends its labels to every waypoint it has not visited. Only the
    two layers' labels are kept whole (misses, time, energy); every label stored leaves a
    trail entry (parent entry, leg level, waypoint: 6 bytes) from which the best plan is
    traced back.

    Returns (status, order, visited count, levels per leg, misses, skipped, energy Wh,
    labels stored, labels created). Status: :data:`IMPROVED`,
    :data:`INCUMBENT_OPTIMAL`, :data:`STOPPED_BY_TIME` or :data:`STOPPED_BY_LABELS`; when
    stopped, the plan returned (if any) is the best found.
    """
    t0 = now()
    n = dist.shape[0] - 1
    nlev = levels.size
    vtop = levels[nlev - 1]
    binom = binomials(n)
    acc = np.zeros(TERMS)
    row = np.empty(nlev)
    drops = 0
    have_pickups = False
    for j in range(1, n + 1):
        if pay[j] > 0:
            drops |= 1 << (j - 1)
        if pay[j] < 0:
            have_pickups = True
    kb = power_row(kind, p, set_mass(m0, pay, drops, acc), levels, mtom, row, False)
    lb_epm_all = row[kb] / levels[kb] if kb >= 0 else 0.0
    # room for every label allowed: memory pages are only taken up as entries are written
    cap = max(max_labels, 1) + 1
    par = np.empty(cap, dtype=np.int32)
    tlvl = np.empty(cap, dtype=np.int8)
    tnode = np.empty(cap, dtype=np.int8)
    par[0] = -1
    tlvl[0] = 0
    tnode[0] = -1
    used = 1  # trail entries
    cand = np.empty((4 * nlev, NCOL))
    created = 0
    best_m = ub_m
    best_s = ub_s
    best_e = ub_e
    best_label = -2  # -2: the incumbent stands; -1: fly nowhere; > 0: a trail entry
    if better(n, n, 0.0, best_m, best_s, best_e):
        best_m = n
        best_s = n
        best_e = 0.0
        best_label = -1
    status = IMPROVED
    work = 0
    next_check = CHECK_EVERY
    # layer 0: the empty set, whose one label (the start, trail entry 0) is at the depot
    prev_pool = np.zeros((1, LIVE))
    prev_miss = np.zeros(1, dtype=np.int8)
    prev_base = 0  # trail entry of the layer pool's first row
    prev_mass = np.full(1, m0)
    prev_start = np.zeros(n, dtype=np.int32)
    prev_cnt = np.zeros(n, dtype=np.int32)
    prev_cnt[0] = 1
    for k in range(1, n + 1):
        count = binom[n, k]
        mass = np.empty(count)
        ret_p = np.empty(count)
        ret_v = np.empty(count)
        lb_epm = np.empty(count)
        filled = layer_tables(
            kind,
            p,
            pay,
            levels,
            mtom,
            m0,
            n,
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
        )
        if not filled:
            status = STOPPED_BY_TIME
            break
        start = np.zeros(count * n, dtype=np.int32)
        cnt = np.zeros(count * n, dtype=np.int32)
        pool = np.empty((cap - used, LIVE))  # pages taken up only as labels are written
        miss = np.empty(cap - used, dtype=np.int8)
        base = used
        skipped = n - k
        sp = (1 << (k - 1)) - 1
        for rp in range(binom[n, k - 1]):
            if rp > 0:
                sp = next_subset(sp)
            npred = 0
            for i in range(n):
                npred += prev_cnt[rp * n + i]
            work += 1
            if work >= next_check:
                next_check = work + CHECK_EVERY
                if out_of_time(t0, time_limit):
                    status = STOPPED_BY_TIME
                    break
            if npred == 0:
                continue
            mp = prev_mass[rp]
            power_row(kind, p, mp, levels, mtom, row, True)
            ph = power_at(kind, p, mp, 0.0)
            for j in range(n):
                if (sp >> j) & 1:
                    continue
                s = sp | (1 << j)
                rs = subset_rank(s, binom)
                node = j + 1
                lbhome = dist[node, 0] * lb_epm[rs] / 3600.0
                cand = grow(cand, 0, npred * nlev)
                nc = 0
                for i in range(n):
                    c = prev_cnt[rp * n + i]
                    if c > 0:
                        a0 = prev_start[rp * n + i]
                        here = 0 if k == 1 else i + 1
                        nc = extend_cols(
                            prev_pool[:, 0],
                            prev_pool[:, 1],
                            prev_miss,
                            a0,
                            a0 + c,
                            row,
                            levels,
                            dist[here, node],
                            dl[node],
                            sv[node],
                            ph,
                            lbhome,
                            budget,
                            cand,
                            nc,
                        )
                created += nc
                work += nc
                # misses no completion can avoid: unvisited waypoints out of reach in time
                w = 0
                for c in range(nc):
                    t2 = cand[c, T]
                    mlb = int(cand[c, M])
                    for q in range(n):
                        if not (s >> q) & 1 and t2 + dist[node, q + 1] / vtop > dl[q + 1]:
                            mlb += 1
                    if mlb > best_m:
                        continue
                    if (
                        mlb == best_m
                        and best_s == 0
                        and cand[c, E] + lbhome >= best_e - ENERGY_TIE_WH
                    ):
                        continue
                    if w != c:
                        cand[w, :] = cand[c, :]
                    w += 1
                if w == 0:
                    continue
                keep = pareto_keep(cand, w, n)
                if used + keep.size > max_labels:
                    status = STOPPED_BY_LABELS
                    break
                first = used - base
                for x in keep:
                    pool[used - base, 0] = cand[x, T]
                    pool[used - base, 1] = cand[x, E]
                    miss[used - base] = int(cand[x, M])
                    par[used] = prev_base + int(cand[x, PAR])
                    tlvl[used] = int(cand[x, LVL])
                    tnode[used] = j
                    used += 1
                start[rs * n + j] = first
                cnt[rs * n + j] = keep.size
                e_home = ret_p[rs] * dist[node, 0] / ret_v[rs] / 3600.0
                for a in range(first, used - base):
                    e_tot = pool[a, 1] + e_home
                    m = int(miss[a]) + skipped
                    if e_tot <= budget + ENERGY_TOL_WH and better(
                        m, skipped, e_tot, best_m, best_s, best_e
                    ):
                        best_m = m
                        best_s = skipped
                        best_e = e_tot
                        best_label = base + a
            if status != IMPROVED:
                break
        if status != IMPROVED:
            break
        prev_pool = pool
        prev_miss = miss
        prev_base = base
        prev_mass = mass
        prev_start = start
        prev_cnt = cnt
    order = np.zeros(n, dtype=np.int64)
    lvls = np.zeros(n + 1, dtype=np.int64)
    nv = 0
    if best_label > 0:
        nv = trail_back(par, tlvl, tnode, best_label, order, lvls)
        sfin = 0
        for d in range(nv):
            sfin |= 1 << order[d]
        lvls[nv] = power_row(kind, p, set_mass(m0, pay, sfin, acc), levels, mtom, row, False)
    elif best_label == -1:
        kr = power_row(kind, p, m0, levels, mtom, row, False)
        lvls[0] = kr if kr >= 0 else 0
    if status == IMPROVED and best_label == -2:
        status = INCUMBENT_OPTIMAL
    return status, order, nv, lvls, best_m, best_s, best_e, used, created
