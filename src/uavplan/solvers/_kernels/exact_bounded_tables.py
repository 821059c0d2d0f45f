"""Completion bounds of the bounded exact kernel (:mod:`uavplan.solvers._kernels.exact_bounded`):
per problem the least leg into each waypoint and the waypoints by deadline, per visited set
the carried mass, the way home and the least energy per metre, per state the unvisited
waypoints' deadlines and least times, and per candidate label whether any completion can
still beat the best plan (misses by Moore and Hodgson's rule, skips by the energy left,
energy by the way home). The pruning rules are argued in :mod:`uavplan.solvers.exact`."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import HAVE_NUMBA, jit
from uavplan.carried_mass import set_mass
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels.common import (
    INF,
    jit_inline,
    power_row,
)
from uavplan.solvers._kernels.exact_bounded_mass import GridAt, carried_profile, profile_j
from uavplan.solvers._kernels.exact_bounded_tree import edge_weights, penalized_tree
from uavplan.solvers._kernels.labels import (
    NODE,
    E,
    M,
    T,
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


Fixed = tuple[
    NDArray[np.int64],
    float,
    int,
    bool,
    float,
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    GridAt,
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.float64],
]
"""Per problem: the waypoint indices by increasing deadline, the top speed (m/s), the
bitmask of the deliveries, whether there are pickups, the least energy per metre with every
parcel dropped (J/m), per node q the least energy per metre of a leg into q (J/m) and of
q's service hover (J), at the lightest mass any flight reaches with q's parcel still on
board (:func:`stop_bounds`), the least energy per metre on a grid of masses, filled as
read, with the grid's place (lightest mass any flight reaches and step, kg) and power model
(:func:`~.exact_bounded_mass.epm_grid`, :data:`~.exact_bounded_mass.GridAt`), and the node
penalties (m) of the spanning-tree bound on a completion visiting every waypoint left
(:func:`~.exact_bounded_tree.tree_penalties`), and per waypoint the other nodes by
increasing penalized edge weight (:func:`~.exact_bounded_tree.penalized_order`); per node
and pair of waypoints the latest departure (s) from the node from which both can still be
reached by their deadlines (:func:`pair_times`), the same for triples of waypoints close in
the order by deadline (:func:`triple_times`), each waypoint's place in that order, and the
trees' edge weights (m, :func:`~.exact_bounded_tree.edge_weights`); per node the
waypoints by distance from it and by the length of the detour through them home
(:func:`~.exact_bounded.node_orders`, :func:`~.exact_bounded.detour_orders`), and the
waypoints by payload (pickups as 0): the per-state bounds read the unvisited waypoints in
these orders instead of sorting them (the same values in the same order, so the same
sums); and the direct flight times at the top speed (s, ``dist / vtop``, the same divisions
the bounds would make)."""

SKIP_BOUNDS = 2
"""Completions skipping 1 to this many of the waypoints left get the penalized tree's bound
less the skipped waypoints' edges (:func:`skip_bounds`). On the scaling suite at n = 25, 2
stores as few labels as 4 or 8 (``base_M_C2``: 689 839, against 1 041 858 with 1 and
1 045 935 with none)."""
SKIP_ROW = 25
"""First scratch row of :func:`skip_bounds` (one per skip count, then one of lengths)."""
IDS_ROW = SKIP_ROW + SKIP_BOUNDS + 1
"""Scratch row of the unvisited waypoints' nodes by deadline (:func:`state_deadlines`)."""
STOPS_ROW = IDS_ROW + 1
"""First of the seven scratch rows of the stop costs (:func:`group_stops`: a group's three
sorted rows and their nodes; the seventh the nodes of a state's own, :func:`stop_costs`)."""
SCRATCH_ROWS = STOPS_ROW + 7
"""Rows of the per-group scratch of the bounds (:func:`group_bounds`, :func:`state_bounds`)."""

BOUND_SLACK = 1e-9
"""Relative slack (dimensionless) taken off every energy bound, so that rounding in the
bound's own sums never prunes a completion the evaluator would accept."""


@jit
def stop_bounds(
    kind: int,
    p: NDArray[np.float64],
    pay: NDArray[np.float64],
    sv: NDArray[np.float64],
    levels: NDArray[np.float64],
    mtom: float,
    m_light: float,
    lb_epm_all: float,
    row: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per node q: the least energy per metre (J/m) of a leg into q and the least energy
    (J) of q's service hover. Both are flown with q's parcel on board (a delivery drops it
    at q; a pickup's is not yet taken), so at a mass of at least ``m_light`` (kg, the
    lightest any flight reaches) plus q's payload if it is a delivery; power grows with
    mass and fewer levels are allowed, so no lighter figure is ever flown."""
    n = pay.size - 1
    epm_q = np.full(n + 1, lb_epm_all)
    stop_j = np.zeros(n + 1)
    hover_light = power_at(kind, p, m_light, 0.0)
    for q in range(1, n + 1):
        mq = m_light + max(pay[q], 0.0)
        kq = power_row(kind, p, mq, levels, mtom, row, False)
        if kq >= 0:
            epm_q[q] = max(lb_epm_all, row[kq] / levels[kq])
        stop_j[q] = max(hover_light, power_at(kind, p, mq, 0.0)) * sv[q]
    return epm_q, stop_j


@jit
def group_bounds(
    sp: int,
    dist: NDArray[np.float64],
    sv: NDArray[np.float64],
    vtop: float,
    pi: NDArray[np.float64],
    order: NDArray[np.int64],
    rows: NDArray[np.float64],
) -> None:
    """For the states grown from the visited set ``sp`` (state (``sp`` + j, j) for each
    unvisited j), into ``rows[5]``, ``rows[6]`` and ``rows[7]`` (``rows[8]`` is scratch):
    per unvisited waypoint node q, the shortest leg into q from another waypoint unvisited
    in ``sp`` (m) and the least time (s) from the arrival at one to the arrival at q (its
    service plus the leg at the top speed ``vtop`` m/s); and the prefix sums (m) of the
    edges, shortest first, of the minimum spanning tree over the unvisited waypoints and
    the depot (:func:`spanning_tree`). A completion from (``sp`` + j, j) is a path from j
    through waypoints unvisited in ``sp`` to the depot, so each of its legs joins two nodes
    of that tree's graph: the figures do not depend on j (from j, the time is that of the
    direct leg, which the caller takes as well)."""
    group_legs(sp, dist, dist / vtop, sv, rows)
    group_trees(sp, edge_weights(dist), pi, order, rows)


@jit
def group_legs(
    sp: int,
    dist: NDArray[np.float64],
    fly: NDArray[np.float64],
    sv: NDArray[np.float64],
    rows: NDArray[np.float64],
) -> None:
    """The first part of :func:`group_bounds`: per unvisited waypoint node q, the shortest
    leg into q (m, ``rows[5]``) and the least time to it (s, ``rows[6]``; ``fly`` the
    direct flight times at the top speed, s, as :data:`Fixed` holds them); and
    ``rows[13, 1]`` = 0 and ``rows[13, 2]`` = 0, the marks that :func:`group_trees` and
    :func:`group_stops` are still to be run."""
    in_m, in_s = rows[5], rows[6]
    rows[13, 1] = 0.0
    rows[13, 2] = 0.0  # the group's sorted stop costs: not yet (group_stops)
    n = dist.shape[0] - 1
    for q in range(n):
        if (sp >> q) & 1:
            continue
        bm = INF
        bs = INF
        for r in range(n):
            if r == q or (sp >> r) & 1:
                continue
            bm = min(bm, dist[r + 1, q + 1])
            bs = min(bs, sv[r + 1] + fly[r + 1, q + 1])
        in_m[q + 1] = bm
        in_s[q + 1] = bs


@jit
def group_trees(
    sp: int,
    em: NDArray[np.float64],
    pi: NDArray[np.float64],
    order: NDArray[np.int64],
    rows: NDArray[np.float64],
) -> None:
    """The second part of :func:`group_bounds`: the spanning trees' prefix sums (m; with
    the depot in ``rows[7]``, without it in ``rows[17]``), the penalized tree's bound
    (m, ``rows[13, 0]``) and the edges of the bounds with skips (:func:`skip_bounds`);
    marks ``rows[13, 1]`` = 1, done (``em``: the edge weights,
    :func:`~.exact_bounded_tree.edge_weights`). Only the energy bounds
    (:func:`state_energy`) use them, so a group none of whose candidates gets that far
    never pays for them."""
    tree = rows[7]
    rows[13, 1] = 1.0
    n = em.shape[0] - 1
    spanning_tree(sp, em, rows[8], tree, True)
    spanning_tree(sp, em, rows[8], rows[17], False)
    pen = penalized_tree(sp, em, pi, rows[8], rows[14], rows[15], rows[16])
    for q in range(n + 1):
        if q == 0 or not (sp >> (q - 1)) & 1:
            pen -= 2.0 * pi[q] if q > 0 else pi[0]
    rows[13, 0] = pen
    skip_bounds(sp, em, pi, order, rows)


@jit
def skip_bounds(
    sp: int,
    em: NDArray[np.float64],
    pi: NDArray[np.float64],
    order: NDArray[np.int64],
    rows: NDArray[np.float64],
) -> None:
    """For the states grown from ``sp``, what the bounds on completions that skip some of
    the waypoints left need (:func:`skip_lengths`): per skip count k = 1 ..
    :data:`SKIP_BOUNDS`, the k + 1 largest over the waypoint nodes q unvisited in ``sp`` of
    ``v_k(q)``, the k-th cheapest penalized edge ``w_qr + pi_q + pi_r`` (m) from q to the
    depot or another unvisited waypoint less ``2 pi_q``: in ``rows[SKIP_ROW + k - 1]``,
    decreasing in entries 0 .. k and their nodes in entries k + 1 .. 2 k + 1 (a state
    leaves out at most one of them, its own waypoint). ``order`` is
    :func:`~.exact_bounded_tree.penalized_order`: q's cheapest edges are those to the first
    nodes of its row not in ``sp``; ``em`` the edge weights
    (:func:`~.exact_bounded_tree.edge_weights`)."""
    n = em.shape[0] - 1
    least = rows[SKIP_ROW + SKIP_BOUNDS]  # scratch: q's cheapest edges, increasing
    for k in range(1, SKIP_BOUNDS + 1):
        for b in range(k + 1):
            rows[SKIP_ROW + k - 1, b] = -INF
            rows[SKIP_ROW + k - 1, k + 1 + b] = -1.0
    for q in range(1, n + 1):
        if (sp >> (q - 1)) & 1:
            continue
        taken = 0
        for b in range(n):
            r = order[q, b]
            if taken == SKIP_BOUNDS:
                break
            if r > 0 and (sp >> (r - 1)) & 1:
                continue
            least[taken] = em[q, r] + pi[q] + pi[r]
            taken += 1
        for b in range(taken, SKIP_BOUNDS):
            least[b] = INF
        for k in range(1, SKIP_BOUNDS + 1):
            top = rows[SKIP_ROW + k - 1]
            x = least[k - 1] - 2.0 * pi[q]
            if x <= top[k]:
                continue
            b = k
            while b > 0 and top[b - 1] < x:
                top[b] = top[b - 1]
                top[k + 1 + b] = top[k + b]
                b -= 1
            top[b] = x
            top[k + 1 + b] = float(q)


@jit_inline
def skip_lengths(node: int, nu: int, pi: NDArray[np.float64], rows: NDArray[np.float64]) -> None:
    """For state (visited set, ``node``) with ``nu`` waypoints left, into
    ``rows[SKIP_ROW + SKIP_BOUNDS, nu - k]`` for k = 1 .. :data:`SKIP_BOUNDS` (and
    ``k < nu``): a lower bound (m) on the length of a completion that skips exactly k of
    them, from the group's :func:`skip_bounds` and penalized tree bound (``rows[13, 0]``),
    at most the bound for k - 1 skips (the one with none: the penalized tree's bound).

    A completion skipping the set Q of k waypoints is a path from ``node`` to the depot
    through the others, a spanning tree of them, the node and the depot in which the node
    and the depot have degree 1 and the rest 2, so it is at least the penalized tree over
    those less their degrees' penalties. Each q of Q has among its k cheapest penalized
    edges one to a node of that tree (at most k - 1 of them lead to the rest of Q), and
    adding those edges spans Q too: so the tree weighs at least the penalized tree over
    every node less the sum of those edges, and the path is at least ``rows[13, 0]`` plus
    ``pi_node`` less the sum of ``v_k(q)`` over Q (Q's penalties are no longer taken back),
    hence less the k largest ``v_k`` of the waypoints left."""
    out = rows[SKIP_ROW + SKIP_BOUNDS]
    whole = rows[13, 0] + pi[node]
    prev = whole
    for k in range(1, min(SKIP_BOUNDS, nu - 1) + 1):
        top = rows[SKIP_ROW + k - 1]
        total = 0.0
        taken = 0
        for b in range(k + 1):
            if taken == k:
                break
            if top[k + 1 + b] == node:
                continue
            total += top[b]
            taken += 1
        prev = min(prev, whole - total)
        out[nu - k] = prev


@jit
def spanning_tree(
    sp: int,
    em: NDArray[np.float64],
    key: NDArray[np.float64],
    tree: NDArray[np.float64],
    with_depot: bool,
) -> None:
    """Prim's minimum spanning tree over the waypoints not in ``sp`` and, ``with_depot``,
    the depot, an edge weighing the shorter of its two legs (to the depot: the leg into
    it): ``tree[K]`` is the sum (m) of its K shortest edges, K = 0 .. their number.
    ``key`` is scratch; ``em`` the edge weights (:func:`~.exact_bounded_tree.edge_weights`:
    the leg into the depot, the shorter of two legs between waypoints)."""
    n = em.shape[0] - 1
    count = 0
    root = -1
    for q in range(n):
        key[q + 1] = -1.0  # not in the graph (or already in the tree)
        if not (sp >> q) & 1:
            key[q + 1] = em[q + 1, 0]
            count += 1
            if root < 0:
                root = q + 1
    if not with_depot and count > 0:  # grow from the first waypoint instead
        key[root] = -1.0
        count -= 1
        for q in range(1, n + 1):
            if key[q] >= 0.0:
                key[q] = em[root, q]
    for e in range(count):  # add the nearest node outside the tree
        v = -1
        for q in range(1, n + 1):
            if key[q] >= 0.0 and (v < 0 or key[q] < key[v]):
                v = q
        tree[e + 1] = key[v]
        key[v] = -1.0
        for q in range(1, n + 1):
            if key[q] >= 0.0:
                key[q] = min(key[q], em[v, q])
    sort_prefix_sums(tree, count)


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
    m_light: float,
    acc: NDArray[np.float64],
    row: NDArray[np.float64],
) -> tuple[float, float, float, float, float, float]:
    """For the visited set ``s``: carried mass (kg), power (W) and speed (m/s) of the
    least-energy way home — the same figures, computed the same way, as the layered DP —
    and the least energy per metre (J/m), the hover power (W) and the mass (kg) at the
    lightest mass any completion can reach (every parcel still on board dropped, no further
    pickup; ``m_light`` kg when there are no pickups): :func:`set_home` and
    :func:`set_light`."""
    mass, ret_p, ret_v = set_home(kind, p, pay, levels, mtom, m0, s, acc, row)
    lb_epm = lb_epm_all
    lb_hover = 0.0
    light = m_light
    if have_pickups:
        lb_epm, lb_hover, light = set_light(kind, p, pay, levels, mtom, m0, s, drops, acc, row)
    return mass, ret_p, ret_v, lb_epm, lb_hover, light


@jit
def set_home(
    kind: int,
    p: NDArray[np.float64],
    pay: NDArray[np.float64],
    levels: NDArray[np.float64],
    mtom: float,
    m0: float,
    s: int,
    acc: NDArray[np.float64],
    row: NDArray[np.float64],
) -> tuple[float, float, float]:
    """The carried mass (kg) after the visited set ``s`` and the power (W) and speed (m/s)
    of the least-energy way home at it."""
    mass = set_mass(m0, pay, s, acc)
    kr = power_row(kind, p, mass, levels, mtom, row, True)
    ret_p = row[kr] if kr >= 0 else INF
    ret_v = levels[kr] if kr >= 0 else 1.0
    return mass, ret_p, ret_v


@jit
def set_light(
    kind: int,
    p: NDArray[np.float64],
    pay: NDArray[np.float64],
    levels: NDArray[np.float64],
    mtom: float,
    m0: float,
    s: int,
    drops: int,
    acc: NDArray[np.float64],
    row: NDArray[np.float64],
) -> tuple[float, float, float]:
    """With pickups: the least energy per metre (J/m), the hover power (W) and the mass (kg)
    at the lightest mass a completion of the visited set ``s`` can reach (every parcel still
    on board dropped, no further pickup; ``drops`` the bitmask of the deliveries)."""
    light = set_mass(m0, pay, s | drops, acc)
    kb = power_row(kind, p, light, levels, mtom, row, False)
    lb_epm = row[kb] / levels[kb] if kb >= 0 else 0.0
    lb_hover = power_at(kind, p, light, 0.0)
    return lb_epm, lb_hover, light


@jit
def state_bounds(
    s: int,
    node: int,
    dist: NDArray[np.float64],
    pay: NDArray[np.float64],
    dl: NDArray[np.float64],
    sv: NDArray[np.float64],
    fixed: Fixed,
    light: tuple[float, float, float],
    scratch: NDArray[np.float64],
) -> int:
    """Completion data of state (``s``, ``node``) shared by its labels, from the group's
    rows 5 to 7 of ``scratch`` (:func:`group_bounds`), into rows 0 to 3: for the
    unvisited waypoints by deadline, the deadline (s), the direct flight time from ``node``
    at the top speed (s) and the least time from the previous arrival (s); and
    ``cum_wh[K]`` (row 3, K = 1 .. how many), the least energy (Wh) of any K further stops
    and the way home after them, the largest of three bounds (see
    :mod:`uavplan.solvers.exact`): the K cheapest legs into a stop with its service hover,
    at the masses of :func:`stop_bounds` (``light``: the lightest reachable mass's energy
    per metre J/m, hover power W and mass kg, when larger), plus the shortest last leg
    home; the K + 1 shortest edges of the group's spanning tree at the lightest mass's
    energy per metre, plus the K least mass and hover surcharges over it; and those edges
    along the carried-mass profile (:func:`~.exact_bounded_mass.carried_profile`) plus
    the K least hovers. Rows 4, 9 to 12 and from :data:`STOPS_ROW` on are scratch (the
    group's rows, :func:`group_legs`, must be of the set ``s`` less ``node``). Returns how
    many unvisited."""
    nu = state_deadlines(s, node, dist, dl, fixed, scratch)
    state_energy(s, node, dist, pay, sv, fixed, light, scratch, nu)
    return nu


@jit_inline
def state_deadlines(
    s: int,
    node: int,
    dist: NDArray[np.float64],
    dl: NDArray[np.float64],
    fixed: Fixed,
    scratch: NDArray[np.float64],
) -> int:
    """The first part of :func:`state_bounds`, all that the bound on misses needs: rows 0
    to 2 (deadline s, direct flight time s, least time s, for the unvisited waypoints by
    deadline). Returns how many unvisited."""
    by_deadline, fly = fixed[0], fixed[18]
    u_dl, u_direct, u_step, in_s = scratch[0], scratch[1], scratch[2], scratch[6]
    ids = scratch[IDS_ROW]
    n = dist.shape[0] - 1
    nu = 0
    for a in range(n):
        q = by_deadline[a]
        if (s >> q) & 1:
            continue
        ids[nu] = q + 1
        u_dl[nu] = dl[q + 1]
        u_direct[nu] = fly[node, q + 1]
        u_step[nu] = min(in_s[q + 1], u_direct[nu])
        nu += 1
    return nu


@jit_inline
def state_energy(
    s: int,
    node: int,
    dist: NDArray[np.float64],
    pay: NDArray[np.float64],
    sv: NDArray[np.float64],
    fixed: Fixed,
    light: tuple[float, float, float],
    scratch: NDArray[np.float64],
    nu: int,
) -> None:
    """The second part of :func:`state_bounds`: ``cum_wh`` (row 3) for the ``nu``
    unvisited waypoints, from the group's rows 5, 7, 13 and 17 (:func:`group_legs`,
    :func:`group_trees`) and its sorted stop costs (:func:`group_stops`, computed here when
    first needed)."""
    grid, grid_at, pi = fixed[7], fixed[8], fixed[9]
    near, by_detour, by_pay = fixed[15], fixed[16], fixed[17]
    lb_epm, _, light_kg = light
    cum_wh, extra = scratch[3], scratch[4]
    tree, hovers, inner = scratch[7], scratch[9], scratch[17]
    detour, far, lp, direct_m = scratch[18], scratch[19], scratch[20], scratch[21]
    n = dist.shape[0] - 1
    keep = 1.0 - BOUND_SLACK
    home_m = INF
    first_m = INF
    for q in range(n):
        if not (s >> q) & 1:
            home_m = min(home_m, dist[q + 1, 0])
            first_m = min(first_m, dist[node, q + 1])
    if not fixed[3] or pay[node] > 0:  # the light figures are the group's (cached_light)
        if scratch[13, 2] == 0.0:
            group_stops(s & ~(1 << (node - 1)), sv, fixed, light, scratch)
        r0 = STOPS_ROW  # the group's sorted costs less node's, as prefix sums
        prefix_without(scratch[r0], scratch[r0 + 3], nu + 1, node, cum_wh)
        prefix_without(scratch[r0 + 1], scratch[r0 + 4], nu + 1, node, extra)
        prefix_without(scratch[r0 + 2], scratch[r0 + 5], nu + 1, node, hovers)
    else:  # a pickup or an empty stop: the light figures are this set's own
        stop_costs(s, sv, fixed, light, scratch, cum_wh, extra, hovers, scratch[STOPS_ROW + 6])
        sort_prefix_sums(cum_wh, nu)
        sort_prefix_sums(extra, nu)
        sort_prefix_sums(hovers, nu)
    unvisited_in(near, node, s, dist, False, direct_m)  # by distance from node, m
    unvisited_in(by_detour, node, s, dist, True, detour)  # by detour home, m
    lp[0] = 0.0  # prefix sums of the payloads (kg, pickups 0), least first
    x = 0
    for a in range(n):
        q = by_pay[a]
        if not (s >> q) & 1:
            lp[x + 1] = lp[x] + max(pay[q + 1], 0.0)
            x += 1
    for a in range(1, nu + 1):  # the a-th further stop is at least this far along (m)
        far[a] = max(inner[a], first_m + inner[a - 1], direct_m[a - 1])
    pos, rate, area = scratch[10], scratch[11], scratch[12]
    nd = carried_profile(
        s, node, dist, pay, (lb_epm, light_kg), grid, grid_at, (nu, far, lp), (pos, rate, area),
        (scratch[22], scratch[23], scratch[24]), near,
    )  # fmt: skip
    home_wh = home_m * lb_epm / 3600.0 * keep
    skip_lengths(node, nu, pi, scratch)
    skips = scratch[SKIP_ROW + SKIP_BOUNDS]
    at = 0
    for a in range(1, nu + 1):
        length = max(tree[a + 1], first_m + home_m + inner[a - 1], detour[a - 1])
        if a == nu:  # every waypoint left: the penalized tree's bound too
            length = max(length, scratch[13, 0] + pi[node])
        elif a >= nu - SKIP_BOUNDS:  # a few skipped: the penalized tree less their edges
            length = max(length, skips[a])
        legs_j, at = profile_j(length, nd, pos, rate, area, at)
        cum_wh[a] = max(
            cum_wh[a] + home_wh,
            length * lb_epm / 3600.0 * keep + extra[a],
            legs_j / 3600.0 * keep + hovers[a],
        )


@jit_inline
def stop_costs(
    s: int,
    sv: NDArray[np.float64],
    fixed: Fixed,
    light: tuple[float, float, float],
    scratch: NDArray[np.float64],
    cum_wh: NDArray[np.float64],
    extra: NDArray[np.float64],
    hovers: NDArray[np.float64],
    ids: NDArray[np.float64],
) -> int:
    """Per waypoint q unvisited in ``s`` (by deadline), from index 1: the least energy (Wh)
    of a stop at q (its leg in, from the group's row 5, and its service hover) into
    ``cum_wh``, its surcharge over the lightest mass's energy per metre into ``extra`` and
    its hover alone into ``hovers`` (:func:`state_energy`; ``light`` the lightest
    reachable mass's energy per metre J/m, hover power W and mass kg), and q's node into
    ``ids``. Returns how many."""
    by_deadline, epm_q, stop_j = fixed[0], fixed[5], fixed[6]
    lb_epm, lb_hover, _ = light
    in_m = scratch[5]
    keep = 1.0 - BOUND_SLACK
    x = 0
    for a in range(by_deadline.size):
        q = by_deadline[a]
        if (s >> q) & 1:
            continue
        epm = max(lb_epm, epm_q[q + 1])
        stop = max(stop_j[q + 1], lb_hover * sv[q + 1])
        cum_wh[x + 1] = (in_m[q + 1] * epm + stop) / 3600.0 * keep
        extra[x + 1] = (in_m[q + 1] * (epm - lb_epm) + stop) / 3600.0 * keep
        hovers[x + 1] = stop / 3600.0 * keep
        ids[x + 1] = q + 1
        x += 1
    return x


@jit
def group_stops(
    sp: int,
    sv: NDArray[np.float64],
    fixed: Fixed,
    light: tuple[float, float, float],
    scratch: NDArray[np.float64],
) -> None:
    """The stop costs of :func:`stop_costs` for every waypoint unvisited in the group's set
    ``sp``, each of the three sorted increasing (from index 1) with its nodes beside it
    (rows :data:`STOPS_ROW` to + 5), and ``scratch[13, 2]`` = 1. A state (``sp`` + j, j)
    whose light figures are the group's (no pickups in the problem, or j a delivery:
    :func:`cached_light`) reads its own as these less j's entry
    (:func:`prefix_without`): the same values in the same order as sorting its own."""
    r0 = STOPS_ROW
    count = stop_costs(sp, sv, fixed, light, scratch, scratch[r0], scratch[r0 + 1],
                       scratch[r0 + 2], scratch[r0 + 3])  # fmt: skip
    for a in range(1, count + 1):
        scratch[r0 + 4, a] = scratch[r0 + 3, a]
        scratch[r0 + 5, a] = scratch[r0 + 3, a]
    for r in range(3):
        sort_with_ids(scratch[r0 + r], scratch[r0 + 3 + r], count)
    scratch[13, 2] = 1.0


@jit_inline
def sort_with_ids(x: NDArray[np.float64], ids: NDArray[np.float64], count: int) -> None:
    """Sort ``x[1 : count + 1]`` increasing (insertion sort, in place), ``ids`` alongside."""
    for a in range(2, count + 1):
        v = x[a]
        w = ids[a]
        b = a - 1
        while b >= 1 and x[b] > v:
            x[b + 1] = x[b]
            ids[b + 1] = ids[b]
            b -= 1
        x[b + 1] = v
        ids[b + 1] = w


@jit_inline
def prefix_without(
    x: NDArray[np.float64], ids: NDArray[np.float64], count: int, node: int,
    out: NDArray[np.float64],
) -> None:  # fmt: skip
    """The prefix sums of ``x[1 : count + 1]`` (sorted, :func:`group_stops`) less the entry
    whose id is ``node``, into ``out`` from index 0 (``out[0]`` = 0)."""
    out[0] = 0.0
    y = 0
    for a in range(1, count + 1):
        if ids[a] == node:
            continue
        out[y + 1] = out[y] + x[a]
        y += 1


@jit_inline
def unvisited_in(
    orders: NDArray[np.int64],
    node: int,
    s: int,
    dist: NDArray[np.float64],
    via_home: bool,
    out: NDArray[np.float64],
) -> None:
    """Into ``out`` from index 0, for the waypoints q unvisited in ``s`` in the order of
    row ``node`` of ``orders``: the distance from ``node`` (m), or with ``via_home`` the
    length of the detour ``node -> q -> depot`` (m); increasing when ``orders`` sorts by
    that figure (:func:`~.exact_bounded.node_orders`, :func:`~.exact_bounded.detour_orders`)."""
    n = dist.shape[0] - 1
    x = 0
    for a in range(n):
        q = orders[node, a]
        if not (s >> q) & 1:
            out[x] = dist[node, q + 1] + dist[q + 1, 0] if via_home else dist[node, q + 1]
            x += 1


@jit_inline
def sort_span(x: NDArray[np.float64], lo: int, hi: int) -> None:
    """Sort ``x[lo:hi]`` increasing, in place (insertion sort: a few dozen values, where a
    library sort's call and its scratch allocation cost more than the sorting)."""
    for a in range(lo + 1, hi):
        v = x[a]
        b = a - 1
        while b >= lo and x[b] > v:
            x[b + 1] = x[b]
            b -= 1
        x[b + 1] = v


@jit_inline
def move_row(cand: NDArray[np.float64], src: int, dst: int) -> None:
    """Copy candidate row ``src`` of ``cand`` onto row ``dst`` (a loop: no slice views)."""
    for col in range(cand.shape[1]):
        cand[dst, col] = cand[src, col]


@jit_inline
def sort_prefix_sums(x: NDArray[np.float64], count: int) -> None:
    """Sort ``x[1 : count + 1]`` increasing (insertion sort, in place), then replace it by
    its prefix sums, with ``x[0] = 0``."""
    sort_span(x, 1, count + 1)
    x[0] = 0.0
    for a in range(count):
        x[a + 1] = x[a] + x[a + 1]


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


PAIR_SLACK_S = 1e-6
"""Seconds added to every latest departure of :func:`pair_times` and :func:`triple_times`
before a label is said to be past it, so that rounding in the tables' own sums never drops
a pair or triple the kernel's sums would still meet."""
TRIPLE_WINDOW = 8
"""The triples of :func:`triple_times` are of waypoints at most this many places apart in
the order by deadline (the waypoints whose deadlines crowd each other). On the scaling
suite at n = 25, 8 stores 0-4 % fewer labels than 6 in the same time (``base_M_C2``:
250 557 against 262 164; 389 405 with pairs alone)."""


@jit
def pair_times(
    dist: NDArray[np.float64], dl: NDArray[np.float64], sv: NDArray[np.float64], vtop: float
) -> NDArray[np.float64]:
    """``tau[j, a, b]``: the latest departure (s) from node ``j`` from which waypoint nodes
    ``a`` and ``b`` can both be reached by their deadlines, over both orders, at the top
    speed ``vtop`` (m/s): ``a`` first needs the departure by ``dl_a - T_ja`` and by
    ``dl_b - T_ja - s_a - T_ab`` (``T`` the direct flight times, ``s`` the service). A
    completion that meets both flies one of the orders with other stops or slower legs
    between them, which (triangle inequality, services >= 0) only arrives later.
    ``tau[j, a, a]`` is the least of ``a``'s (no pair with ``a`` can be missed before it),
    inf where either is the depot."""
    n = dist.shape[0] - 1
    tau = np.full((n + 1, n + 1, n + 1), INF)
    for j in range(n + 1):
        for a in range(1, n + 1):
            ta = dist[j, a] / vtop
            for b in range(a + 1, n + 1):
                tb = dist[j, b] / vtop
                first_a = min(dl[a] - ta, dl[b] - ta - sv[a] - dist[a, b] / vtop)
                first_b = min(dl[b] - tb, dl[a] - tb - sv[b] - dist[b, a] / vtop)
                latest = max(first_a, first_b)
                tau[j, a, b] = latest
                tau[j, b, a] = latest
                tau[j, a, a] = min(tau[j, a, a], latest)
                tau[j, b, b] = min(tau[j, b, b], latest)
    return tau


@jit
def triple_times(
    dist: NDArray[np.float64],
    dl: NDArray[np.float64],
    sv: NDArray[np.float64],
    vtop: float,
    by_deadline: NDArray[np.int64],
) -> NDArray[np.float64]:
    """``tau3[j, r, d1, d2]``: the latest departure (s) from node ``j`` from which the
    waypoints of places ``r``, ``r + d1`` and ``r + d2`` in the order by deadline
    (``0 < d1 < d2 <= TRIPLE_WINDOW``) can all three be reached by their deadlines, over the
    six orders, at the top speed ``vtop`` (m/s), as in :func:`pair_times`; inf elsewhere,
    but ``tau3[j, r, 0, 0]``, the least of place ``r``'s (none led by ``r`` can be missed
    before it)."""
    n = dist.shape[0] - 1
    w = TRIPLE_WINDOW
    tau3 = np.full((n + 1, max(n, 1), w + 1, w + 1), INF)
    fly = dist / vtop  # the direct flight times (s), each the same division as in the loop
    tri = np.empty(3, dtype=np.int64)
    for r in range(n):
        for d1 in range(1, w + 1):
            for d2 in range(d1 + 1, w + 1):
                if r + d2 >= n:
                    continue
                tri[0] = by_deadline[r] + 1
                tri[1] = by_deadline[r + d1] + 1
                tri[2] = by_deadline[r + d2] + 1
                for j in range(n + 1):
                    latest = -INF
                    for o in range(6):  # first tri[o // 2], then the other two either way
                        x = tri[o // 2]
                        y = tri[(o // 2 + 1 + o % 2) % 3]
                        z = tri[(o // 2 + 2 - o % 2) % 3]
                        tx = fly[j, x]
                        ty = tx + sv[x] + fly[x, y]
                        tz = ty + sv[y] + fly[y, z]
                        latest = max(latest, min(dl[x] - tx, dl[y] - ty, dl[z] - tz))
                    tau3[j, r, d1, d2] = latest
                    tau3[j, r, 0, 0] = min(tau3[j, r, 0, 0], latest)
    return tau3


@jit_inline
def pair_reach(
    t: float, node: int, nu: int, fixed: Fixed, scratch: NDArray[np.float64]
) -> tuple[int, int]:
    """Most unvisited waypoints any completion leaving ``node`` at ``t`` (s) can reach by
    their deadlines, by pairs: of the ``nu`` unvisited (rows 0, 1 and :data:`IDS_ROW` of
    ``scratch``: deadline, direct flight time at the top speed and node, by deadline,
    :func:`state_deadlines`) those whose direct flight is still on time, less one for each
    of a set of disjoint pairs no order of which meets both (:func:`pair_times`), chosen
    greedily by deadline (each holds a miss); and the pairs' nodes, as a bitmask."""
    tau = fixed[11]
    u_dl, u_direct, ids = scratch[0], scratch[1], scratch[IDS_ROW]
    ok = 0
    pairs = 0
    taken = 0
    for x in range(nu):
        if t + u_direct[x] > u_dl[x]:
            continue
        ok += 1
        a = int(ids[x])
        if (taken >> a) & 1 or not t > tau[node, a, a] + PAIR_SLACK_S:
            continue  # (or every pair with a is still met in some order)
        for y in range(x + 1, nu):
            b = int(ids[y])
            if (taken >> b) & 1 or t + u_direct[y] > u_dl[y]:
                continue
            if t > tau[node, a, b] + PAIR_SLACK_S:
                taken |= (1 << a) | (1 << b)
                pairs += 1
                break
    return ok - pairs, taken


@jit_inline
def triple_reach(
    t: float,
    s: int,
    node: int,
    nu: int,
    dist: NDArray[np.float64],
    dl: NDArray[np.float64],
    fixed: Fixed,
    scratch: NDArray[np.float64],
    reach: int,
    taken: int,
) -> int:
    """:func:`pair_reach`'s count ``reach`` (its pairs' nodes ``taken``) less one for each of
    a set of disjoint triples of the other waypoints still directly on time, at most
    :data:`TRIPLE_WINDOW` places apart by deadline, no order of which meets all three
    (:func:`triple_times`), chosen greedily by deadline (each holds a miss)."""
    by_deadline, tau3, place, fly = fixed[0], fixed[12], fixed[13], fixed[18]
    u_dl, u_direct, ids = scratch[0], scratch[1], scratch[IDS_ROW]
    n = dist.shape[0] - 1
    for x in range(nu):
        a = int(ids[x])
        if (taken >> a) & 1 or t + u_direct[x] > u_dl[x]:
            continue
        r = place[a - 1]
        if not t > tau3[node, r, 0, 0] + PAIR_SLACK_S:
            continue  # every triple led by a is still met in some order
        top = min(TRIPLE_WINDOW, n - 1 - r)
        found = False
        for d1 in range(1, top + 1):
            b = by_deadline[r + d1] + 1
            if (s >> (b - 1)) & 1 or (taken >> b) & 1 or t + fly[node, b] > dl[b]:
                continue
            for d2 in range(d1 + 1, top + 1):
                c = by_deadline[r + d2] + 1
                if (s >> (c - 1)) & 1 or (taken >> c) & 1 or t + fly[node, c] > dl[c]:
                    continue
                if t > tau3[node, r, d1, d2] + PAIR_SLACK_S:
                    taken |= (1 << a) | (1 << b) | (1 << c)
                    reach -= 1
                    found = True
                    break
            if found:
                break
    return reach


@jit_inline
def conflict_reach(
    t: float,
    s: int,
    node: int,
    nu: int,
    dist: NDArray[np.float64],
    dl: NDArray[np.float64],
    fixed: Fixed,
    scratch: NDArray[np.float64],
) -> int:
    """The bound on the deadlines still reachable by conflicts of state (``s``, ``node``)
    at time ``t`` (s): :func:`pair_reach`, then :func:`triple_reach` (as
    :func:`bounded_candidates` applies them)."""
    by_pairs, taken = pair_reach(t, node, nu, fixed, scratch)
    return triple_reach(t, s, node, nu, dist, dl, fixed, scratch, by_pairs, taken)


@jit_inline
def cannot_win(
    m: int,
    reach: int,
    e: float,
    lbhome: float,
    budget: float,
    nu: int,
    cum_wh: NDArray[np.float64],
    best_m: int,
    best_s: int,
    best_e: float,
) -> bool:
    """Whether no completion of a label (misses ``m``, energy ``e`` Wh; at most ``reach``
    of the ``nu`` unvisited waypoints reachable by their deadlines, :func:`on_time_most`)
    can be strictly better than the best plan (``best_m``, ``best_s``, ``best_e``);
    ``cum_wh[K]`` (K >= 1) is the least energy (Wh) of K further stops and the way home
    (:func:`state_bounds`), ``lbhome`` that of flying home at once."""
    if m + nu < best_m:  # fewer misses even if every remaining waypoint is missed
        return False
    visits = 0  # most further stops the energy pays for
    while visits < nu and e + cum_wh[visits + 1] <= budget + ENERGY_TOL_WH:
        visits += 1
    on_time = min(reach, visits)
    mlb = m + nu - on_time
    if mlb != best_m:
        return mlb > best_m
    slb = nu - visits
    if slb != best_s:
        return slb > best_s
    e_lb = e + lbhome
    if nu > slb:  # a completion as good skips exactly slb: it makes nu - slb stops
        e_lb = max(e_lb, e + cum_wh[nu - slb])
    return e_lb >= best_e - ENERGY_TIE_WH


@jit_inline
def keep_promising(
    cand: NDArray[np.float64],
    nc: int,
    nu: int,
    lbhome: float,
    budget: float,
    scratch: NDArray[np.float64],
    best_m: int,
    best_s: int,
    best_e: float,
) -> int:
    """Move to the front of ``cand[:nc]``, in order, the candidates that may still beat the
    best plan; each candidate's column :data:`~.labels.NODE` holds how many unvisited
    waypoints it can reach by their deadlines (:func:`bounded_candidates`), ``scratch``
    row 3 the state's cumulative energies (:func:`state_energy`). Returns how many."""
    cum_wh = scratch[3]
    w = 0
    for c in range(nc):
        if cannot_win(
            int(cand[c, M]),
            int(cand[c, NODE]),
            cand[c, E],
            lbhome,
            budget,
            nu,
            cum_wh,
            best_m,
            best_s,
            best_e,
        ):
            continue
        if w != c:
            move_row(cand, c, w)
        w += 1
    return w


@jit_inline
def bounded_candidates(
    cand: NDArray[np.float64],
    nc: int,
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
    best_m: int,
    best_s: int,
    best_e: float,
) -> int:
    """:func:`keep_promising` for the candidates at state (``s``, ``node``), with the
    state's completion data (:func:`state_bounds`, from the group's rows of ``scratch``);
    ``light`` is the least energy per metre (J/m) and the hover power (W) at the lightest
    reachable mass. Returns how many.

    The bound on misses is the least of Moore and Hodgson's count (:func:`on_time_most`)
    and the conflicts' (:func:`pair_reach`, :func:`triple_reach`), each taken no larger
    than that of any candidate of the state with no later time (flying its route from
    that time meets as many deadlines), so that it never falls as a candidate's time grows.
    The energy bounds cost far more than the bound on misses, and a candidate that loses on
    misses alone loses whatever its energy (:func:`cannot_win` counts at most as many
    stops on time): those are dropped first, the others keep their count of reachable
    waypoints in column :data:`~.labels.NODE`, and the energy bounds (and the group's
    trees, :func:`group_trees`) are computed only when some candidate is left. The
    survivors are those of :func:`cannot_win` alone, in the same order."""
    nu = state_deadlines(s, node, dist, dl, fixed, scratch)
    u_dl, u_direct, u_step, heap = scratch[0], scratch[1], scratch[2], scratch[4]
    bounded = 0  # how many candidates have their bound on misses computed
    for c in range(nc):
        m = int(cand[c, M])
        cand[c, NODE] = -1.0  # not needed when every remaining waypoint may be missed
        if m + nu >= best_m:
            bounded += 1
            reach = on_time_most(cand[c, T], nu, u_dl, u_direct, u_step, heap)
            if m + nu - reach <= best_m:
                by_pairs, taken = pair_reach(cand[c, T], node, nu, fixed, scratch)
                reach = min(reach, by_pairs)
                if m + nu - reach <= best_m:
                    by_triples = triple_reach(
                        cand[c, T], s, node, nu, dist, dl, fixed, scratch, by_pairs, taken
                    )
                    reach = min(reach, by_triples)
            cand[c, NODE] = reach
    if bounded > 1:  # a label no later than another reaches as many on time (same route)
        for c in range(nc):
            if cand[c, NODE] >= 0.0:
                for d in range(nc):
                    if cand[d, NODE] >= 0.0 and cand[d, T] <= cand[c, T]:
                        cand[c, NODE] = min(cand[c, NODE], cand[d, NODE])
    w = 0
    for c in range(nc):
        reach = nu if cand[c, NODE] < 0.0 else int(cand[c, NODE])
        if cand[c, NODE] >= 0.0 and int(cand[c, M]) + nu - reach > best_m:
            continue
        if w != c:
            move_row(cand, c, w)
        cand[w, NODE] = reach
        w += 1
    if w == 0:
        return 0
    if scratch[13, 1] == 0.0:
        group_trees(s & ~(1 << (node - 1)), fixed[14], fixed[9], fixed[10], scratch)
    state_energy(s, node, dist, pay, sv, fixed, light, scratch, nu)
    return keep_promising(cand, w, nu, lbhome, budget, scratch, best_m, best_s, best_e)


@jit_inline
def table_slot(seen: dict[int, int], tab: NDArray[np.float64], s: int) -> int:
    """The row of ``tab`` that holds the visited set ``s``'s tables, taken when ``s`` is
    first met in the layer (its column 6 then 0: the way home and power row not yet
    filled, :func:`~.exact_bounded_layers.grow_group`)."""
    if s in seen:
        return seen[s]
    slot = len(seen)
    seen[s] = slot
    tab[slot, 6] = 0.0
    return slot


@jit_inline
def cached_light(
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
) -> tuple[float, float, float]:
    """The lightest reachable mass's figures of :func:`set_tables` for the visited set
    ``s`` (energy per metre J/m, hover power W, mass kg): the problem's own when there are
    no pickups, else computed once per layer for each set of pickups visited, on which
    alone they depend (the lightest mass is that of ``s | drops``, the same bitmask for
    every ``s`` with the same waypoints outside ``drops``); ``seen`` maps the key
    ``-1 - (s & ~drops)`` (negative: apart from the sets' own keys) to its row of ``tab``,
    columns 3 to 5."""
    drops, have_pickups, lb_epm_all, grid_at = fixed[2], fixed[3], fixed[4], fixed[8]
    if not have_pickups:
        return lb_epm_all, 0.0, grid_at[0]
    key = -1 - (s & ~drops)
    new = key not in seen
    slot = table_slot(seen, tab, key)
    if new:
        lb_epm, lb_hover, light = set_light(kind, p, pay, levels, mtom, m0, s, drops, acc, row)
        tab[slot, 3], tab[slot, 4], tab[slot, 5] = lb_epm, lb_hover, light
    return tab[slot, 3], tab[slot, 4], tab[slot, 5]
