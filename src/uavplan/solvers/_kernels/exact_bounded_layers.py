"""Layers of the bounded exact kernel (:mod:`uavplan.solvers._kernels.exact_bounded`): one
layer holds the labels of the visited sets of one size, as a sorted list of states (set,
last waypoint) with their label ranges; a layer is grown from the previous one by extending
every state's labels to every unvisited waypoint, dropping the candidates the completion
bounds (:mod:`uavplan.solvers._kernels.exact_bounded_tables`) rule out, keeping the
Pareto-optimal rest and flying them home."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit, jit_nogil
from uavplan.carried_mass import TERMS
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels.common import (
    CHECK_EVERY,
    INF,
    better,
    jit_inline,
    out_of_time,
)
from uavplan.solvers._kernels.exact_bounded_tables import (
    SCRATCH_ROWS,
    Fixed,
    bounded_candidates,
    cached_light,
    group_legs,
    int_dict,
    set_home,
    table_slot,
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
from uavplan.tolerances import ENERGY_TOL_WH

Prev = tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.int8],
    int,
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.float64],
]
"""A finished layer: its labels' times (s), energies (Wh) and misses, the trail entry of its
first label, per state (by set, then last waypoint) the last waypoint, first label and
label count, and per visited set its bitmask, first state (one more entry closes the last
set), carried mass (kg) and row of the power table; then that table: per row the power (W)
at each speed level at the set's mass, inf where not allowed or dominated (the row of
:func:`~.common.power_row` with dominated levels pruned, computed once per set when its
way home is, :func:`grow_group`; 8 bytes per level and set, for the two live layers)."""
Layer = tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.int8],
    int,
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.float64],
    int,
    NDArray[np.int64],
    NDArray[np.float64],
]
"""A layer as it is built: label columns and first trail entry as in :data:`Prev`, then per
state in creation order its last waypoint, first label, label count, visited set and carried
mass, the number of states, per state the row of its set in the power table and that table
(as in :data:`Prev`)."""
Trail = tuple[NDArray[np.int32], NDArray[np.int8], NDArray[np.int8]]
"""Per label stored: the parent's trail entry, the leg's speed level and the waypoint."""

Problem = tuple[
    int,
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    float,
    float,
    float,
]
"""The kernel's problem arguments: power model family and parameters, distances (m),
payloads (kg), deadlines (s), service times (s), speed levels (m/s), maximum take-off mass
(kg), take-off mass (kg), budget (Wh)."""
Pool = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int8], int]
"""A layer's label columns being written (times s, energies Wh, misses) and the trail entry
of its first row."""
NewStates = tuple[
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.float64],
    NDArray[np.int64],
]
"""Per state of a layer being built, in creation order: last waypoint, first pool row, label
count, visited set, carried mass (kg) and row of the set in the power table."""
Buffers = tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.float64],
    NDArray[np.float64],
]
"""Scratch of a layer: a power row, a carried-mass accumulator, the completion bounds'
rows, the small Pareto filter's two buffers and the per-set table (:func:`grow_group`:
columns 0 to 2 the set's mass, way home's power and speed, 6 whether filled, 7 its row of
the power table; 3 to 5 :func:`~.exact_bounded_tables.cached_light`'s)."""

SMALL = 48
"""Candidate counts up to which the Pareto filter sorts in place (insertion sort)."""


@jit
def pareto_small(
    cand: NDArray[np.float64],
    nc: int,
    n_miss: int,
    order: NDArray[np.int64],
    best_e: NDArray[np.float64],
) -> int:
    """:func:`uavplan.solvers._kernels.pareto_keep` without allocating, for few candidates:
    the same rows in the same order (by time, then energy, then misses, ties by position),
    written to the front of ``order``; ``best_e`` is scratch of ``n_miss + 2`` entries.
    Returns how many."""
    for a in range(nc):  # stable insertion sort by (time, energy, misses)
        b = a - 1
        while b >= 0 and (
            cand[order[b], T] > cand[a, T]
            or (
                cand[order[b], T] == cand[a, T]
                and (
                    cand[order[b], E] > cand[a, E]
                    or (cand[order[b], E] == cand[a, E] and cand[order[b], M] > cand[a, M])
                )
            )
        ):
            order[b + 1] = order[b]
            b -= 1
        order[b + 1] = a
    best_e[: n_miss + 2] = INF
    nk = 0
    for a in range(nc):
        x = order[a]
        m = int(cand[x, M])
        lim = INF
        for q in range(min(m, n_miss + 1) + 1):
            lim = min(lim, best_e[q])
        if lim <= cand[x, E]:
            continue
        order[nk] = x
        nk += 1
        best_e[m] = min(best_e[m], cand[x, E])
    return nk


@jit
def regroup(
    sets: NDArray[np.int64],
    last: NDArray[np.int64],
    mass: NDArray[np.float64],
    rows: NDArray[np.int64],
    nst: int,
) -> tuple[
    NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.int64]
]:
    """The order of the ``nst`` new states by (set, last waypoint), and their groups by
    set in that order: the set of each group, where its states start (one more entry
    closes the last group), its carried mass (kg) and its row of the power table."""
    order = np.argsort(sets[:nst] * 64 + last[:nst], kind="mergesort")
    g_set, g_first, g_mass, g_row = order_groups(order, sets, mass, rows, nst)
    return order, g_set, g_first, g_mass, g_row


@jit
def order_groups(
    order: NDArray[np.int64],
    sets: NDArray[np.int64],
    mass: NDArray[np.float64],
    rows: NDArray[np.int64],
    nst: int,
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.int64]]:
    """The groups of :func:`regroup` once ``order`` (the states' sorted positions) is known."""
    g_set = np.empty(nst, dtype=np.int64)
    g_first = np.empty(nst + 1, dtype=np.int64)
    g_mass = np.empty(nst)
    g_row = np.empty(nst, dtype=np.int64)
    ng = 0
    for a in range(nst):
        x = order[a]
        if ng == 0 or sets[x] != g_set[ng - 1]:
            g_set[ng] = sets[x]
            g_first[ng] = a
            g_mass[ng] = mass[x]
            g_row[ng] = rows[x]
            ng += 1
    g_first[ng] = nst
    return g_set[:ng], g_first[: ng + 1], g_mass[:ng], g_row[:ng]


@jit_inline
def extend_group(
    prev_t: NDArray[np.float64],
    prev_e: NDArray[np.float64],
    prev_m: NDArray[np.int8],
    st_last: NDArray[np.int64],
    st_start: NDArray[np.int64],
    st_cnt: NDArray[np.int64],
    x0: int,
    x1: int,
    row: NDArray[np.float64],
    levels: NDArray[np.float64],
    dist: NDArray[np.float64],
    node: int,
    deadline: float,
    service: float,
    hover_w: float,
    lbhome: float,
    budget: float,
    cand: NDArray[np.float64],
) -> int:
    """Extend the labels of states ``x0`` to ``x1`` (one visited set, by last waypoint) to
    waypoint node ``node``, into ``cand`` (which must have room); returns how many."""
    nc = 0
    for x in range(x0, x1):
        a0 = st_start[x]
        nc = extend_cols(
            prev_t,
            prev_e,
            prev_m,
            a0,
            a0 + st_cnt[x],
            row,
            levels,
            dist[st_last[x] + 1, node],
            deadline,
            service,
            hover_w,
            lbhome,
            budget,
            cand,
            nc,
        )
    return nc


@jit
def store_labels(
    cand: NDArray[np.float64],
    keep: NDArray[np.int64],
    pool_t: NDArray[np.float64],
    pool_e: NDArray[np.float64],
    pool_m: NDArray[np.int8],
    base: int,
    used: int,
    prev_base: int,
    par: NDArray[np.int32],
    tlvl: NDArray[np.int8],
    tnode: NDArray[np.int8],
    j: int,
) -> int:
    """Write the candidates ``keep`` as labels at waypoint ``j``: their (time, energy,
    misses) into the layer's pool (row = trail entry - ``base``) and their trail entries
    from ``used`` on; returns the new trail length."""
    for x in keep:
        pool_t[used - base] = cand[x, T]
        pool_e[used - base] = cand[x, E]
        pool_m[used - base] = int(cand[x, M])
        par[used] = prev_base + int(cand[x, PAR])
        tlvl[used] = int(cand[x, LVL])
        tnode[used] = j
        used += 1
    return used


@jit
def close_labels(
    pool_e: NDArray[np.float64],
    pool_m: NDArray[np.int8],
    a0: int,
    a1: int,
    base: int,
    e_home: float,
    skipped: int,
    budget: float,
    best_m: int,
    best_s: int,
    best_e: float,
    best_label: int,
) -> tuple[int, int, float, int]:
    """Fly pool rows ``a0`` to ``a1`` home (``e_home`` Wh), skipping ``skipped``
    waypoints, and keep the first strictly better plan each time; returns the best
    (misses, skipped, energy Wh, trail entry)."""
    for a in range(a0, a1):
        e_tot = pool_e[a] + e_home
        m = int(pool_m[a]) + skipped
        if e_tot <= budget + ENERGY_TOL_WH and better(m, skipped, e_tot, best_m, best_s, best_e):
            best_m = m
            best_s = skipped
            best_e = e_tot
            best_label = base + a
    return best_m, best_s, best_e, best_label


@jit_inline
def survivors(
    cand: NDArray[np.float64],
    nc: int,
    left: int,
    s: int,
    node: int,
    dist: NDArray[np.float64],
    pay: NDArray[np.float64],
    dl: NDArray[np.float64],
    sv: NDArray[np.float64],
    fixed: Fixed,
    light: tuple[float, float, float],
    lbhome: float,
    budget: float,
    scratch: NDArray[np.float64],
    best: tuple[int, int, float],
    small_keep: NDArray[np.int64],
    small_e: NDArray[np.float64],
) -> NDArray[np.int64]:
    """The rows of ``cand[:nc]`` (labels at state (``s``, ``node``), ``left`` waypoints
    unvisited) to store: those that may still beat ``best`` and are Pareto-optimal;
    ``light`` is the least energy per metre (J/m), hover power (W) and mass (kg) at the
    lightest reachable mass, ``scratch`` holds the group's rows of
    :func:`~.exact_bounded_tables.group_legs` (rows 5 and 6)."""
    best_m, best_s, best_e = best
    n = dist.shape[0] - 1
    worst = 0
    for c in range(nc):
        worst = max(worst, int(cand[c, M]))
    w = nc
    if worst + left >= best_m:  # some candidate may need its bounds
        w = bounded_candidates(
            cand, nc, s, node, dist, pay, dl, sv, fixed, light, lbhome, budget, scratch,
            best_m, best_s, best_e,
        )  # fmt: skip
    if w <= SMALL:
        return small_keep[: pareto_small(cand, w, n, small_keep, small_e)]
    return pareto_keep(cand, w, n)


@jit_nogil
def grow_layer(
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
    k: int,
    fixed: Fixed,
    prev: Prev,
    trail: Trail,
    used: int,
    max_labels: int,
    best: tuple[int, int, float, int],
    t0: float,
    time_limit: float,
    g0: int,
    g1: int,
) -> tuple[
    int,
    int,
    int,
    tuple[int, int, float, int],
    Layer,
]:
    """Build layer ``k`` (visited sets of size ``k``) from the states of layer ``k - 1``
    (``prev``) of its visited sets ``g0`` to ``g1`` (all of them: 0 and their count; a part,
    for :mod:`uavplan.solvers.exact_chunks`, which runs parts on threads: compiled without
    the interpreter's lock): every set extends its labels to every waypoint it has not
    visited, the candidates that cannot win are dropped, the Pareto-optimal rest stored and
    flown home.

    Returns (status: 0 done, 2 time limit, 3 label limit; trail length; labels created;
    best (misses, skipped, energy, trail entry); the new layer: pool columns, trail entry of
    its first row, and per state (in creation order) last waypoint, first pool row, label
    count, visited set and carried mass, the number of states, per state its set's row of
    the power table, and that table, :data:`Layer`)."""
    g_first, st_cnt = prev[8], prev[6]
    n = dist.shape[0] - 1
    room = layer_room(st_cnt, g_first[g0], g_first[g1], n, k, levels.size, max_labels, used)
    pool = (np.empty(room), np.empty(room), np.empty(room, dtype=np.int8), used)
    cap = (g1 - g0) * (n - k + 1)
    new = (np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64),
           np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64), np.empty(cap),
           np.empty(cap, dtype=np.int64))  # fmt: skip
    # the new sets' power rows: each stores a label, so at most min(cap, room) of them; the
    # pages are only taken up as rows are written (growing it instead would copy it)
    power = np.empty((max(min(cap, room), 1), levels.size))
    bufs = (np.empty(levels.size), np.zeros(TERMS), np.empty((SCRATCH_ROWS, 2 * n + 4)),
            np.empty(SMALL, dtype=np.int64), np.empty(n + 2), np.empty((2 * cap, 8)))  # fmt: skip
    seen = int_dict()  # visited set (and pickups visited) -> row of bufs[5]: mass, way home, light
    cand = np.empty((4 * levels.size, NCOL))
    problem = (kind, p, dist, pay, dl, sv, levels, mtom, m0, budget)
    counts = (0, 0, 0, 0, 0)  # status, labels created, work, states, power rows
    next_check = CHECK_EVERY
    for g in range(g0, g1):
        work = counts[2]
        for x in range(g_first[g], g_first[g + 1]):
            work += st_cnt[x]
        counts = (counts[0], counts[1], work + 1, counts[3], counts[4])
        if counts[2] >= next_check:
            next_check = counts[2] + CHECK_EVERY
            if out_of_time(t0, time_limit):
                counts = (2, counts[1], counts[2], counts[3], counts[4])
                break
        cand, used, counts, best = grow_group(
            problem, k, fixed, prev, g, trail, used, max_labels, best, pool, new, bufs, seen,
            cand, power, counts,
        )  # fmt: skip
        if counts[0] != 0:
            break
    layer = (pool[0], pool[1], pool[2], pool[3], new[0], new[1], new[2], new[3], new[4], counts[3],
             new[5], power[: counts[4]])  # fmt: skip
    return counts[0], used, counts[1], best, layer


@jit
def grow_group(
    problem: Problem,
    k: int,
    fixed: Fixed,
    prev: Prev,
    g: int,
    trail: Trail,
    used: int,
    max_labels: int,
    best: tuple[int, int, float, int],
    pool: Pool,
    new: NewStates,
    bufs: Buffers,
    seen: dict[int, int],
    cand: NDArray[np.float64],
    power: NDArray[np.float64],
    counts: tuple[int, int, int, int, int],
) -> tuple[NDArray[np.float64], int, tuple[int, int, int, int, int], tuple[int, int, float, int]]:
    """Extend the labels of the visited set ``g`` of ``prev`` to every waypoint it has not
    visited into layer ``k`` (:func:`grow_layer`): its new states go to ``new``, their
    labels to ``pool`` and the trail, their sets' power rows to ``power`` (which has a row
    for every set that can store a label). Returns the candidate buffer (grown if needed),
    the trail length, (status, labels created, work, states, power rows) and the best
    plan."""
    kind, p, dist, pay, dl, sv, levels, mtom, m0, budget = problem
    prev_t, prev_e, prev_m, prev_base, st_last, st_start, st_cnt = prev[:7]
    g_set, g_first, g_mass, g_row, prev_power = prev[7:]
    pool_t, pool_e, pool_m, base = pool
    new_last, new_start, new_cnt, new_set, new_mass, new_row = new
    row_s, acc, scratch, small_keep, small_e, tab = bufs
    status, created, work, nst, nrow = counts
    best_m, best_s, best_e, best_label = best
    n = dist.shape[0] - 1
    sp, x0, x1 = g_set[g], g_first[g], g_first[g + 1]
    row = prev_power[g_row[g]]  # power_row at the set's mass, dominated levels pruned
    ph = power_at(kind, p, g_mass[g], 0.0)
    cand = grow(cand, 0, sum_counts(st_cnt, x0, x1) * levels.size)
    group_legs(sp, dist, fixed[18], sv, scratch)  # the trees: when first needed
    for j in range(n):
        if (sp >> j) & 1:
            continue
        s = sp | (1 << j)
        node = j + 1
        lb_epm, lb_hover, light_kg = cached_light(
            seen, tab, s, kind, p, pay, levels, mtom, m0, fixed, acc, row_s
        )
        lbhome = dist[node, 0] * lb_epm / 3600.0
        nc = extend_group(
            prev_t, prev_e, prev_m, st_last, st_start, st_cnt, x0, x1, row, levels,
            dist, node, dl[node], sv[node], ph, lbhome, budget, cand,
        )  # fmt: skip
        created += nc
        work += nc
        if nc == 0:
            continue
        keep = survivors(
            cand, nc, n - k, s, node, dist, pay, dl, sv, fixed, (lb_epm, lb_hover, light_kg),
            lbhome, budget, scratch, (best_m, best_s, best_e), small_keep, small_e,
        )  # fmt: skip
        if keep.size == 0:
            continue
        if used + keep.size > max_labels:
            status = 3
            break
        slot = table_slot(seen, tab, s)
        if tab[slot, 6] == 0.0:  # the set's way home and power row, once per layer
            mass, ret_p, ret_v = set_home(kind, p, pay, levels, mtom, m0, s, acc, row_s)
            tab[slot, 0], tab[slot, 1], tab[slot, 2], tab[slot, 6] = mass, ret_p, ret_v, 1.0
            for v in range(levels.size):
                power[nrow, v] = row_s[v]
            tab[slot, 7] = nrow
            nrow += 1
        mass_s, ret_p, ret_v = tab[slot, 0], tab[slot, 1], tab[slot, 2]
        first = used - base
        used = store_labels(
            cand, keep, pool_t, pool_e, pool_m, base, used, prev_base, trail[0], trail[1],
            trail[2], j,
        )  # fmt: skip
        new_last[nst], new_start[nst], new_cnt[nst] = j, first, keep.size
        new_set[nst], new_mass[nst], new_row[nst] = s, mass_s, int(tab[slot, 7])
        nst += 1
        e_home = ret_p * dist[node, 0] / ret_v / 3600.0
        best_m, best_s, best_e, best_label = close_labels(
            pool_e, pool_m, first, used - base, base, e_home, n - k, budget,
            best_m, best_s, best_e, best_label,
        )  # fmt: skip
    counts = (status, created, work, nst, nrow)
    return cand, used, counts, (best_m, best_s, best_e, best_label)


@jit
def layer_room(
    st_cnt: NDArray[np.int64],
    x0: int,
    x1: int,
    n: int,
    k: int,
    nlev: int,
    max_labels: int,
    used: int,
) -> int:
    """Room for every label layer ``k`` may store, grown from states ``x0`` to ``x1`` with
    ``st_cnt`` labels each (``nlev`` speed levels, the trail holding ``used`` of at most
    ``max_labels + 1``): at most one per candidate, and no more than the cap leaves."""
    most = sum_counts(st_cnt, x0, x1) * (n - k + 1) * nlev
    return min(max_labels + 1 - used, most)


@jit
def sum_counts(cnt: NDArray[np.int64], x0: int, x1: int) -> int:
    """``cnt[x0:x1].sum()`` as an integer loop."""
    total = 0
    for x in range(x0, x1):
        total += cnt[x]
    return total
