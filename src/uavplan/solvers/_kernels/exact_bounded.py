"""Compiled kernel of the exact solver: the bounded, sparse label-setting DP.

Same recurrence, same order of work and same tie rule as the layered DP
(:func:`uavplan.solvers._kernels.exact.exact_kernel`), so it returns the same plan bit for bit;
what differs is what it keeps (see :mod:`uavplan.solvers.exact` for why each rule is safe):

- only the visited sets that hold a label are kept, layer by layer (by size), as a sorted
  list of states (set, last waypoint) with their label ranges: memory follows the labels,
  not ``C(n, n/2)``;
- each candidate label is bounded from below before it is kept: its misses by the waypoints
  it can no longer reach in time plus those a one-machine schedule relaxation (Moore and
  Hodgson's rule over the least time into each waypoint) cannot fit, its skips by how many
  further stops its energy can pay for at the lightest reachable mass, and its energy by
  the least energy of the way home (or of visiting every remaining waypoint when it may
  skip none). A label whose bound cannot beat the best plan so far is dropped.

Conventions are those of :mod:`uavplan.solvers._kernels` (node 0 the depot, distances m,
times s, energies Wh).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import HAVE_NUMBA, jit
from uavplan.carried_mass import TERMS, set_mass
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels.common import (
    CHECK_EVERY,
    INF,
    better,
    now,
    out_of_time,
    power_row,
)
from uavplan.solvers._kernels.exact_sets import trail_back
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

if HAVE_NUMBA:  # pragma: no cover - depends on the environment
    from numba import types
    from numba.typed import Dict

    @jit
    def int_dict() -> dict[int, int]:
        """An empty integer -> integer dictionary usable in compiled code."""
        return Dict.empty(key_type=types.int64, value_type=types.int64)

else:  # pragma: no cover - depends on the environment

    def int_dict() -> dict[int, int]:
        """An empty integer -> integer dictionary."""
        return {}


Fixed = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64], float, int, bool, float]
"""Per problem: :func:`static_bounds`' three arrays, the top speed (m/s), the bitmask of the
deliveries, whether there are pickups, and the least energy per metre with every parcel
dropped (J/m)."""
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
]
"""A finished layer: its labels' times (s), energies (Wh) and misses, the trail entry of its
first label, per state (by set, then last waypoint) the last waypoint, first label and
label count, and per visited set its bitmask, first state (one more entry closes the last
set) and carried mass (kg)."""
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
]
"""A layer as it is built: label columns and first trail entry as in :data:`Prev`, then per
state in creation order its last waypoint, first label, label count, visited set and carried
mass, and the number of states."""
Trail = tuple[NDArray[np.int32], NDArray[np.int8], NDArray[np.int8]]
"""Per label stored: the parent's trail entry, the leg's speed level and the waypoint."""

SMALL = 48
"""Candidate counts up to which the Pareto filter sorts in place (insertion sort)."""

BOUND_SLACK = 1e-9
"""Relative slack (dimensionless) taken off every energy bound, so that rounding in the
bound's own sums never prunes a completion the evaluator would accept."""


@jit
def static_bounds(
    dist: NDArray[np.float64], sv: NDArray[np.float64], dl: NDArray[np.float64], vtop: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Per waypoint node q: the shortest leg into q from another waypoint (m), the least
    time (s) from the arrival at another waypoint to the arrival at q (its service plus the
    leg at the top speed ``vtop`` m/s), and the waypoint indices by increasing deadline."""
    n = dist.shape[0] - 1
    into_m = np.full(n + 1, INF)
    into_s = np.full(n + 1, INF)
    for q in range(1, n + 1):
        for r in range(1, n + 1):
            if r != q:
                into_m[q] = min(into_m[q], dist[r, q])
                into_s[q] = min(into_s[q], sv[r] + dist[r, q] / vtop)
    by_deadline = np.argsort(dl[1:], kind="mergesort")
    return into_m, into_s, by_deadline


@jit
def set_tables(
    kind: int,
    p: NDArray[np.float64],
    pay: NDArray[np.float64],
    levels: NDArray[np.float64],
    mtom: float,
    m0: float,
    s: int,
    drops: int,
    have_pickups: bool,
    lb_epm_all: float,
    acc: NDArray[np.float64],
    row: NDArray[np.float64],
) -> tuple[float, float, float, float]:
    """For the visited set ``s``: carried mass (kg), power (W) and speed (m/s) of the
    least-energy way home, and the least energy per metre (J/m) at the lightest mass any
    completion can reach — the same figures, computed the same way, as the layered DP."""
    mass = set_mass(m0, pay, s, acc)
    kr = power_row(kind, p, mass, levels, mtom, row, True)
    ret_p = row[kr] if kr >= 0 else INF
    ret_v = levels[kr] if kr >= 0 else 1.0
    lb_epm = lb_epm_all
    if have_pickups:
        kb = power_row(kind, p, set_mass(m0, pay, s | drops, acc), levels, mtom, row, False)
        lb_epm = row[kb] / levels[kb] if kb >= 0 else 0.0
    return mass, ret_p, ret_v, lb_epm


@jit
def state_bounds(
    s: int,
    node: int,
    dist: NDArray[np.float64],
    dl: NDArray[np.float64],
    vtop: float,
    into_m: NDArray[np.float64],
    into_s: NDArray[np.float64],
    by_deadline: NDArray[np.int64],
    lb_epm: float,
    u_dl: NDArray[np.float64],
    u_direct: NDArray[np.float64],
    u_step: NDArray[np.float64],
    cum_wh: NDArray[np.float64],
) -> tuple[int, float]:
    """Completion data of state (``s``, ``node``) shared by its labels. For the unvisited
    waypoints by deadline: the deadline (s), the direct flight time from ``node`` at the top
    speed (s) and the least time from the previous arrival (s). ``cum_wh[K]``: the least
    energy (Wh) of the legs into the K cheapest of them. Returns (how many, least energy
    of the last leg home from one of them, Wh)."""
    n = dist.shape[0] - 1
    nu = 0
    home_m = INF
    for a in range(n):
        q = by_deadline[a]
        if (s >> q) & 1:
            continue
        u_dl[nu] = dl[q + 1]
        u_direct[nu] = dist[node, q + 1] / vtop
        u_step[nu] = min(into_s[q + 1], u_direct[nu])
        cum_wh[nu + 1] = into_m[q + 1] * lb_epm / 3600.0 * (1.0 - BOUND_SLACK)
        home_m = min(home_m, dist[q + 1, 0])
        nu += 1
    for a in range(2, nu + 1):  # sort the leg energies (insertion sort, in place)
        x = cum_wh[a]
        b = a - 1
        while b >= 1 and cum_wh[b] > x:
            cum_wh[b + 1] = cum_wh[b]
            b -= 1
        cum_wh[b + 1] = x
    cum_wh[0] = 0.0
    for a in range(nu):
        cum_wh[a + 1] = cum_wh[a] + cum_wh[a + 1]
    return nu, home_m * lb_epm / 3600.0 * (1.0 - BOUND_SLACK)


@jit
def on_time_most(
    t: float,
    nu: int,
    u_dl: NDArray[np.float64],
    u_direct: NDArray[np.float64],
    u_step: NDArray[np.float64],
    heap: NDArray[np.float64],
) -> int:
    """Most unvisited waypoints any completion from time ``t`` (s) can reach by their
    deadlines: Moore and Hodgson's rule over jobs of length ``u_step`` (the least time
    between two arrivals), leaving out those whose direct flight is already late."""
    clock = t
    size = 0
    for a in range(nu):
        if t + u_direct[a] > u_dl[a]:
            continue
        clock += u_step[a]
        c = size  # push u_step[a] onto the max-heap
        size += 1
        heap[c] = u_step[a]
        while c > 0 and heap[(c - 1) // 2] < heap[c]:
            heap[(c - 1) // 2], heap[c] = heap[c], heap[(c - 1) // 2]
            c = (c - 1) // 2
        if clock > u_dl[a]:
            clock -= heap[0]  # drop the longest job
            size -= 1
            heap[0] = heap[size]
            c = 0
            while True:
                big = c
                for ch in (2 * c + 1, 2 * c + 2):
                    if ch < size and heap[ch] > heap[big]:
                        big = ch
                if big == c:
                    break
                heap[c], heap[big] = heap[big], heap[c]
                c = big
    return size


@jit
def cannot_win(
    m: int,
    t: float,
    e: float,
    lbhome: float,
    budget: float,
    nu: int,
    u_dl: NDArray[np.float64],
    u_direct: NDArray[np.float64],
    u_step: NDArray[np.float64],
    cum_wh: NDArray[np.float64],
    home_wh: float,
    heap: NDArray[np.float64],
    best_m: int,
    best_s: int,
    best_e: float,
) -> bool:
    """Whether no completion of a label (misses ``m``, time ``t`` s, energy ``e`` Wh) can
    be strictly better than the best plan (``best_m``, ``best_s``, ``best_e``)."""
    if m + nu < best_m:  # fewer misses even if every remaining waypoint is missed
        return False
    visits = 0  # most further stops the energy pays for
    while visits < nu and e + cum_wh[visits + 1] + home_wh <= budget + ENERGY_TOL_WH:
        visits += 1
    on_time = min(on_time_most(t, nu, u_dl, u_direct, u_step, heap), visits)
    mlb = m + nu - on_time
    if mlb != best_m:
        return mlb > best_m
    slb = nu - visits
    if slb != best_s:
        return slb > best_s
    e_lb = e + lbhome
    if slb == 0 and nu > 0:
        e_lb = max(e_lb, e + cum_wh[nu] + home_wh)
    return e_lb >= best_e - ENERGY_TIE_WH


@jit
def keep_promising(
    cand: NDArray[np.float64],
    nc: int,
    nu: int,
    lbhome: float,
    budget: float,
    scratch: NDArray[np.float64],
    home_wh: float,
    best_m: int,
    best_s: int,
    best_e: float,
) -> int:
    """Move to the front of ``cand[:nc]``, in order, the candidates that may still beat the
    best plan; ``scratch`` holds the state's rows from :func:`state_bounds` (deadlines,
    direct times, step times, cumulative energies) and a heap. Returns how many."""
    w = 0
    for c in range(nc):
        if cannot_win(
            int(cand[c, M]),
            cand[c, T],
            cand[c, E],
            lbhome,
            budget,
            nu,
            scratch[0],
            scratch[1],
            scratch[2],
            scratch[3],
            home_wh,
            scratch[4],
            best_m,
            best_s,
            best_e,
        ):
            continue
        if w != c:
            cand[w, :] = cand[c, :]
        w += 1
    return w


@jit
def bounded_candidates(
    cand: NDArray[np.float64],
    nc: int,
    s: int,
    node: int,
    dist: NDArray[np.float64],
    dl: NDArray[np.float64],
    fixed: Fixed,
    lb_epm: float,
    lbhome: float,
    budget: float,
    scratch: NDArray[np.float64],
    best_m: int,
    best_s: int,
    best_e: float,
) -> int:
    """:func:`keep_promising` for the candidates at state (``s``, ``node``) once the
    state's completion data (:func:`state_bounds`) is in ``scratch``; returns how many."""
    into_m, into_s, by_deadline, vtop, _, _, _ = fixed
    nu, home_wh = state_bounds(
        s, node, dist, dl, vtop, into_m, into_s, by_deadline, lb_epm,
        scratch[0], scratch[1], scratch[2], scratch[3],
    )  # fmt: skip
    return keep_promising(cand, nc, nu, lbhome, budget, scratch, home_wh, best_m, best_s, best_e)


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
    nst: int,
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """The order of the ``nst`` new states by (set, last waypoint), and their groups by
    set in that order: the set of each group, where its states start (one more entry
    closes the last group) and its carried mass (kg)."""
    order = np.argsort(sets[:nst] * 64 + last[:nst], kind="mergesort")
    g_set, g_first, g_mass = order_groups(order, sets, mass, nst)
    return order, g_set, g_first, g_mass


@jit
def order_groups(
    order: NDArray[np.int64],
    sets: NDArray[np.int64],
    mass: NDArray[np.float64],
    nst: int,
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """The groups of :func:`regroup` once ``order`` (the states' sorted positions) is known."""
    g_set = np.empty(nst, dtype=np.int64)
    g_first = np.empty(nst + 1, dtype=np.int64)
    g_mass = np.empty(nst)
    ng = 0
    for a in range(nst):
        x = order[a]
        if ng == 0 or sets[x] != g_set[ng - 1]:
            g_set[ng] = sets[x]
            g_first[ng] = a
            g_mass[ng] = mass[x]
            ng += 1
    g_first[ng] = nst
    return g_set[:ng], g_first[: ng + 1], g_mass[:ng]


@jit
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


@jit
def cached_tables(
    seen: dict[int, int],
    tab: NDArray[np.float64],
    s: int,
    kind: int,
    p: NDArray[np.float64],
    pay: NDArray[np.float64],
    levels: NDArray[np.float64],
    mtom: float,
    m0: float,
    fixed: Fixed,
    acc: NDArray[np.float64],
    row: NDArray[np.float64],
) -> tuple[float, float, float, float]:
    """:func:`set_tables` of the visited set ``s``, computed once per layer: ``seen`` maps
    the sets met so far to their row of ``tab``."""
    if s in seen:
        slot = seen[s]
    else:
        slot = len(seen)
        seen[s] = slot
        _, _, _, _, drops, have_pickups, lb_epm_all = fixed
        tab[slot, 0], tab[slot, 1], tab[slot, 2], tab[slot, 3] = set_tables(
            kind, p, pay, levels, mtom, m0, s, drops, have_pickups, lb_epm_all, acc, row
        )
    return tab[slot, 0], tab[slot, 1], tab[slot, 2], tab[slot, 3]


@jit
def survivors(
    cand: NDArray[np.float64],
    nc: int,
    left: int,
    s: int,
    node: int,
    dist: NDArray[np.float64],
    dl: NDArray[np.float64],
    fixed: Fixed,
    lb_epm: float,
    lbhome: float,
    budget: float,
    scratch: NDArray[np.float64],
    best: tuple[int, int, float],
    small_keep: NDArray[np.int64],
    small_e: NDArray[np.float64],
) -> NDArray[np.int64]:
    """The rows of ``cand[:nc]`` (labels at state (``s``, ``node``), ``left`` waypoints
    unvisited) to store: those that may still beat ``best`` and are Pareto-optimal."""
    best_m, best_s, best_e = best
    n = dist.shape[0] - 1
    worst = 0
    for c in range(nc):
        worst = max(worst, int(cand[c, M]))
    w = nc
    if worst + left >= best_m:  # some candidate may need its bounds
        w = bounded_candidates(
            cand, nc, s, node, dist, dl, fixed, lb_epm, lbhome, budget, scratch,
            best_m, best_s, best_e,
        )  # fmt: skip
    if w <= SMALL:
        return small_keep[: pareto_small(cand, w, n, small_keep, small_e)]
    return pareto_keep(cand, w, n)


@jit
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
) -> tuple[
    int,
    int,
    int,
    tuple[int, int, float, int],
    Layer,
]:
    """Build layer ``k`` (visited sets of size ``k``) from the states of layer ``k - 1``
    (``prev``): every set extends its labels to every waypoint it has not visited, the
    candidates that cannot win are dropped, the Pareto-optimal rest stored and flown home.

    Returns (status: 0 done, 2 time limit, 3 label limit; trail length; labels created;
    best (misses, skipped, energy, trail entry); the new layer: pool columns, trail entry of
    its first row, and per state (in creation order) last waypoint, first pool row, label
    count, visited set and carried mass, and the number of states)."""
    prev_t, prev_e, prev_m, prev_base, st_last, st_start, st_cnt, g_set, g_first, g_mass = prev
    par, tlvl, tnode = trail
    best_m, best_s, best_e, best_label = best
    n = dist.shape[0] - 1
    nlev = levels.size
    row = np.empty(nlev)
    row_s = np.empty(nlev)
    acc = np.zeros(TERMS)
    scratch = np.empty((5, n + 1))
    small_keep = np.empty(SMALL, dtype=np.int64)
    small_e = np.empty(n + 2)
    cand = np.empty((4 * nlev, NCOL))
    room = max_labels + 1 - used
    pool_t = np.empty(room)
    pool_e = np.empty(room)
    pool_m = np.empty(room, dtype=np.int8)
    base = used
    ng = g_set.size
    cap = ng * (n - k + 1)
    new_last = np.empty(cap, dtype=np.int64)
    new_start = np.empty(cap, dtype=np.int64)
    new_cnt = np.empty(cap, dtype=np.int64)
    new_set = np.empty(cap, dtype=np.int64)
    new_mass = np.empty(cap)
    nst = 0
    seen = int_dict()  # visited set -> row of tab (carried mass, way home, energy bound)
    tab = np.empty((cap, 4))
    created = 0
    status = 0
    work = 0
    next_check = CHECK_EVERY
    for g in range(ng):
        sp = g_set[g]
        x0 = g_first[g]
        x1 = g_first[g + 1]
        npred = 0
        for x in range(x0, x1):
            npred += st_cnt[x]
        work += 1 + npred
        if work >= next_check:
            next_check = work + CHECK_EVERY
            if out_of_time(t0, time_limit):
                status = 2
                break
        power_row(kind, p, g_mass[g], levels, mtom, row, True)
        ph = power_at(kind, p, g_mass[g], 0.0)
        cand = grow(cand, 0, npred * nlev)
        for j in range(n):
            if (sp >> j) & 1:
                continue
            s = sp | (1 << j)
            node = j + 1
            mass_s, ret_p, ret_v, lb_epm = cached_tables(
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
                cand, nc, n - k, s, node, dist, dl, fixed, lb_epm, lbhome, budget, scratch,
                (best_m, best_s, best_e), small_keep, small_e,
            )  # fmt: skip
            if keep.size == 0:
                continue
            if used + keep.size > max_labels:
                status = 3
                break
            first = used - base
            used = store_labels(
                cand, keep, pool_t, pool_e, pool_m, base, used, prev_base, par, tlvl, tnode, j
            )
            new_last[nst] = j
            new_start[nst] = first
            new_cnt[nst] = keep.size
            new_set[nst] = s
            new_mass[nst] = mass_s
            nst += 1
            e_home = ret_p * dist[node, 0] / ret_v / 3600.0
            best_m, best_s, best_e, best_label = close_labels(
                pool_e, pool_m, first, used - base, base, e_home, n - k, budget,
                best_m, best_s, best_e, best_label,
            )  # fmt: skip
        if status != 0:
            break
    layer = (pool_t, pool_e, pool_m, base, new_last, new_start, new_cnt, new_set, new_mass, nst)
    return status, used, created, (best_m, best_s, best_e, best_label), layer


@jit
def exact_bounded_kernel(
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
    """Proven optimum over the speed levels, with the arguments and results of
    :func:`uavplan.solvers._kernels.exact.exact_kernel` (the same plan, bit for bit); see
    :mod:`uavplan.solvers.exact` for the recurrence and the pruning rules."""
    t0 = now()
    n = dist.shape[0] - 1
    vtop = levels[levels.size - 1]
    into_m, into_s, by_deadline = static_bounds(dist, sv, dl, vtop)
    acc = np.zeros(TERMS)
    row = np.empty(levels.size)
    drops = 0
    have_pickups = False
    for j in range(1, n + 1):
        if pay[j] > 0:
            drops |= 1 << (j - 1)
        if pay[j] < 0:
            have_pickups = True
    kb = power_row(kind, p, set_mass(m0, pay, drops, acc), levels, mtom, row, False)
    lb_epm_all = row[kb] / levels[kb] if kb >= 0 else 0.0
    fixed = (into_m, into_s, by_deadline, vtop, drops, have_pickups, lb_epm_all)
    cap = max(max_labels, 1) + 1  # memory pages are only taken up as entries are written
    trail = (
        np.empty(cap, dtype=np.int32),
        np.empty(cap, dtype=np.int8),
        np.empty(cap, dtype=np.int8),
    )
    trail[0][0] = -1
    trail[1][0] = 0
    trail[2][0] = -1
    best = (ub_m, ub_s, ub_e, -2)  # trail entry -2: the incumbent; -1: fly nowhere
    if better(n, n, 0.0, ub_m, ub_s, ub_e):
        best = (n, n, 0.0, -1)
    one = np.zeros(1, dtype=np.int64)
    prev = (np.zeros(1), np.zeros(1), np.zeros(1, dtype=np.int8), 0, one - 1, one.copy(),
            one + 1, one.copy(), np.array([0, 1], dtype=np.int64), np.full(1, m0))  # fmt: skip
    used = 1
    created = 0
    status = 0
    for k in range(1, n + 1):
        if prev[7].size == 0:
            break
        status, used, made, best, layer = grow_layer(
            kind, p, dist, pay, dl, sv, levels, mtom, m0, budget, k, fixed, prev, trail,
            used, max_labels, best, t0, time_limit,
        )  # fmt: skip
        created += made
        if status != 0:
            break
        pool_t, pool_e, pool_m, base, last, start, cnt, sets, mass, nst = layer
        order, g_set, g_first, g_mass = regroup(sets, last, mass, nst)
        prev = (pool_t, pool_e, pool_m, base, last[order], start[order], cnt[order],
                g_set, g_first, g_mass)  # fmt: skip
    return finish(kind, p, pay, levels, mtom, m0, trail, best, status, used, created)


@jit
def finish(
    kind: int,
    p: NDArray[np.float64],
    pay: NDArray[np.float64],
    levels: NDArray[np.float64],
    mtom: float,
    m0: float,
    trail: Trail,
    best: tuple[int, int, float, int],
    status: int,
    used: int,
    created: int,
) -> tuple[int, NDArray[np.int64], int, NDArray[np.int64], int, int, float, int, int]:
    """Trace the best plan back and return the kernel's results (see
    :func:`exact_bounded_kernel`); status 0 becomes 1 when the incumbent stood."""
    n = pay.size - 1
    best_m, best_s, best_e, best_label = best
    acc = np.zeros(TERMS)
    row = np.empty(levels.size)
    order = np.zeros(n, dtype=np.int64)
    lvls = np.zeros(n + 1, dtype=np.int64)
    nv = 0
    if best_label > 0:
        nv = trail_back(trail[0], trail[1], trail[2], best_label, order, lvls)
        sfin = 0
        for d in range(nv):
            sfin |= 1 << order[d]
        lvls[nv] = power_row(kind, p, set_mass(m0, pay, sfin, acc), levels, mtom, row, False)
    elif best_label == -1:
        kr = power_row(kind, p, m0, levels, mtom, row, False)
        lvls[0] = kr if kr >= 0 else 0
    if status == 0 and best_label == -2:
        status = 1
    return status, order, nv, lvls, best_m, best_s, best_e, used, created
