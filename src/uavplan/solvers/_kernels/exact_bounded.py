"""Compiled kernel of the exact solver: the bounded, sparse label-setting DP.

Same recurrence, same order of work and same tie rule as the layered DP
(:func:`uavplan.solvers._kernels.exact.exact_kernel`), so it returns the same plan bit for bit;
what differs is what it keeps (see :mod:`uavplan.solvers.exact` for why each rule is safe):

- only the visited sets that hold a label are kept, layer by layer (by size), as a sorted
  list of states (set, last waypoint) with their label ranges and, per set, its row of
  powers per speed level (computed once, with its way home, and read again when the set's
  labels are extended): memory follows the labels, not ``C(n, n/2)``;
- each candidate label is bounded from below before it is kept: its misses by the waypoints
  it can no longer reach in time plus those a one-machine schedule relaxation (Moore and
  Hodgson's rule over the least time into each waypoint) cannot fit, or one per pair and
  per triple of disjoint waypoints no order of which meets them all, its skips by how many
  further stops its energy can pay for, and its energy by the least energy of the way home
  (or of the stops a completion as good as the best must make). The energy of k further
  stops is bounded by the legs into them at their parcels' masses, by spanning trees and
  forests of the waypoints left (with Held and Karp's node penalties for the path through
  all of them, or through all but one or two, less the skipped ones' cheapest edges), and
  by the mass each parcel still on board must be carried. A label whose
  bound cannot beat the best plan so far is dropped.

The completion bounds are in :mod:`.exact_bounded_tables` (with :mod:`.exact_bounded_tree`
and :mod:`.exact_bounded_mass`), the layers in :mod:`.exact_bounded_layers`. Conventions
are those of :mod:`uavplan.solvers._kernels` (node 0 the depot, distances m, times s,
energies Wh).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import TERMS, set_mass
from uavplan.solvers._kernels.common import (
    better,
    now,
    power_row,
)
from uavplan.solvers._kernels.exact_bounded_layers import (
    Prev,
    Trail,
    grow_layer,
    layer_room,
    regroup,
)
from uavplan.solvers._kernels.exact_bounded_mass import epm_grid
from uavplan.solvers._kernels.exact_bounded_tables import (
    Fixed,
    pair_times,
    stop_bounds,
    triple_times,
)
from uavplan.solvers._kernels.exact_bounded_tree import (
    edge_weights,
    penalized_order,
    tree_penalties,
)
from uavplan.solvers._kernels.exact_sets import trail_back

TRAIL_START = 1 << 16
"""Entries of the label trail at the start (it doubles, or grows to what a layer may store,
as the layers need, up to the cap): a trail allocated at the cap at once (8.4 million
entries, 50 MB of address space) costs about 30 us to map and unmap, a tenth of the kernel
on a small problem."""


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
    fixed = problem_bounds(kind, p, dist, pay, dl, sv, levels, mtom, m0)
    cap = max(max_labels, 1) + 1
    trail, best, prev = layer_zero(kind, p, n, levels, mtom, m0, ub_m, ub_s, ub_e, cap)
    used = 1
    created = 0
    status = 0
    for k in range(1, n + 1):
        if prev[7].size == 0:
            break
        room = layer_room(prev[6], 0, prev[6].size, n, k, levels.size, max_labels, used)
        need = used + room  # its pool's
        if need > trail[0].size:
            trail = grown_trail(trail, used, min(cap, max(2 * trail[0].size, need)))
        status, used, made, best, layer = grow_layer(
            kind, p, dist, pay, dl, sv, levels, mtom, m0, budget, k, fixed, prev, trail,
            used, max_labels, best, t0, time_limit, 0, prev[7].size,
        )  # fmt: skip
        created += made
        if status != 0:
            break
        pool_t, pool_e, pool_m, base, last, start, cnt, sets, mass, nst, rows, power = layer
        order, g_set, g_first, g_mass, g_row = regroup(sets, last, mass, rows, nst)
        prev = (pool_t, pool_e, pool_m, base, last[order], start[order], cnt[order],
                g_set, g_first, g_mass, g_row, power)  # fmt: skip
    return finish(kind, p, pay, levels, mtom, m0, trail, best, status, used, created)


@jit
def layer_zero(
    kind: int,
    p: NDArray[np.float64],
    n: int,
    levels: NDArray[np.float64],
    mtom: float,
    m0: float,
    ub_m: int,
    ub_s: int,
    ub_e: float,
    cap: int,
) -> tuple[Trail, tuple[int, int, float, int], Prev]:
    """What the layers start from (kernel arguments as in :func:`exact_bounded_kernel`;
    ``cap`` the trail's most entries): the trail, holding its root (grown as the layers
    need it, up to the cap), the best plan (trail entry -2: the incumbent; -1: fly
    nowhere) and layer 0, the depot's state with its one label."""
    first = min(cap, TRAIL_START)
    trail = (
        np.empty(first, dtype=np.int32),
        np.empty(first, dtype=np.int8),
        np.empty(first, dtype=np.int8),
    )
    trail[0][0] = -1
    trail[1][0] = 0
    trail[2][0] = -1
    best = (ub_m, ub_s, ub_e, -2)
    if better(n, n, 0.0, ub_m, ub_s, ub_e):
        best = (n, n, 0.0, -1)
    one = np.zeros(1, dtype=np.int64)
    power = np.empty((1, levels.size))  # the depot's power row
    power_row(kind, p, m0, levels, mtom, power[0], True)
    prev = (np.zeros(1), np.zeros(1), np.zeros(1, dtype=np.int8), 0, one - 1, one.copy(),
            one + 1, one.copy(), np.array([0, 1], dtype=np.int64), np.full(1, m0), one.copy(),
            power)  # fmt: skip
    return trail, best, prev


@jit
def grown_trail(trail: Trail, used: int, size: int) -> Trail:
    """A trail of ``size`` entries holding the first ``used`` of ``trail``."""
    out = (
        np.empty(size, dtype=np.int32),
        np.empty(size, dtype=np.int8),
        np.empty(size, dtype=np.int8),
    )
    out[0][:used] = trail[0][:used]
    out[1][:used] = trail[1][:used]
    out[2][:used] = trail[2][:used]
    return out


@jit
def problem_bounds(
    kind: int,
    p: NDArray[np.float64],
    dist: NDArray[np.float64],
    pay: NDArray[np.float64],
    dl: NDArray[np.float64],
    sv: NDArray[np.float64],
    levels: NDArray[np.float64],
    mtom: float,
    m0: float,
) -> Fixed:
    """The completion bounds' figures per problem (:data:`~.exact_bounded_tables.Fixed`),
    with the kernel's arguments."""
    n = dist.shape[0] - 1
    vtop = levels[levels.size - 1]
    by_deadline = np.argsort(dl[1:], kind="mergesort")
    acc = np.zeros(TERMS)
    row = np.empty(levels.size)
    drops = 0
    have_pickups = False
    for j in range(1, n + 1):
        if pay[j] > 0:
            drops |= 1 << (j - 1)
        if pay[j] < 0:
            have_pickups = True
    m_light = set_mass(m0, pay, drops, acc)
    kb = power_row(kind, p, m_light, levels, mtom, row, False)
    lb_epm_all = row[kb] / levels[kb] if kb >= 0 else 0.0
    epm_q, stop_j = stop_bounds(kind, p, pay, sv, levels, mtom, m_light, lb_epm_all, row)
    m_heavy = m0
    for j in range(1, n + 1):
        m_heavy -= min(pay[j], 0.0)
    grid, grid_at = epm_grid(kind, p, levels, mtom, m_light, m_heavy)
    em = edge_weights(dist)
    pi = tree_penalties(em)
    return (
        by_deadline,
        vtop,
        drops,
        have_pickups,
        lb_epm_all,
        epm_q,
        stop_j,
        grid,
        grid_at,
        pi,
        penalized_order(em, pi),
        pair_times(dist, dl, sv, vtop),
        triple_times(dist, dl, sv, vtop, by_deadline),
        np.argsort(by_deadline, kind="mergesort"),
        em,
        node_orders(dist),
        detour_orders(dist),
        np.argsort(np.maximum(pay[1:], 0.0), kind="mergesort"),
        dist / vtop,
    )


@jit
def node_orders(dist: NDArray[np.float64]) -> NDArray[np.int64]:
    """Per node (row), the waypoints (0-based) by increasing distance from it (m), ties by
    index: a state's unvisited waypoints by distance are this row less the visited ones."""
    n = dist.shape[0] - 1
    out = np.empty((n + 1, n), dtype=np.int64)
    for j in range(n + 1):
        out[j] = np.argsort(dist[j, 1:], kind="mergesort")
    return out


@jit
def detour_orders(dist: NDArray[np.float64]) -> NDArray[np.int64]:
    """Per node j (row), the waypoints q (0-based) by increasing length (m) of the detour
    j -> q -> depot, ``dist[j, q + 1] + dist[q + 1, 0]``."""
    n = dist.shape[0] - 1
    out = np.empty((n + 1, n), dtype=np.int64)
    for j in range(n + 1):
        out[j] = np.argsort(dist[j, 1:] + dist[1:, 0], kind="mergesort")
    return out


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
