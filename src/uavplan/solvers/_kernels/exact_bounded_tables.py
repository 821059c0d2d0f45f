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
from uavplan.solvers._kernels.common import (
    INF,
    power_row,
)
from uavplan.solvers._kernels.labels import (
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


Fixed = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64], float, int, bool, float]
"""Per problem: :func:`static_bounds`' three arrays, the top speed (m/s), the bitmask of the
deliveries, whether there are pickups, and the least energy per metre with every parcel
dropped (J/m)."""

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
