"""Compiled kernels shared by the solvers (numba, with a pure-Python fallback).

Conventions shared by every kernel:

- node 0 is the depot, node ``i + 1`` is waypoint ``i``; ``dist`` is the (n+1, n+1)
  distance matrix (m); ``pay``, ``dl`` and ``sv`` hold payload (kg), deadline (s) and
  service time (s) per node (index 0 unused);
- ``levels`` are the quantized speeds (m/s, increasing); a leg flies at one level;
- a leg's energy is ``P(mass, v) * l / v / 3600`` Wh and a service hover
  ``P(mass, 0) * s / 3600`` Wh, computed with the same expressions, in the same order, as
  :func:`uavplan.schedule.evaluate`, so a kernel's figures equal the evaluator's.
- the carried mass after a set of stops comes from :mod:`uavplan.carried_mass` (one
  correctly rounded sum), so it is the same bit for bit in every kernel and the evaluator;
- labels are (misses, time, energy): a label dominates another at the same state when it is
  no worse in all three;
- a ``time_limit`` (s) of 0 or less means none; a kernel cut by its limit returns the best
  result found so far and says so.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import HAVE_NUMBA, jit
from uavplan.carried_mass import (
    TERMS,
    mass_add,
    mass_after,
    mass_begin,
    mass_copy,
    mass_value,
    set_mass,
)
from uavplan.power.kernel import max_speed_at, power_at
from uavplan.tolerances import ENERGY_TIE_WH, ENERGY_TOL_WH, MASS_TOL_KG, SPEED_TOL_MS

INF = np.inf
CHECK_EVERY = 2048
"""Units of work (labels or candidates handled) between two readings of the clock."""

if HAVE_NUMBA:  # pragma: no cover - depends on the environment
    from numba import objmode

    @jit
    def now() -> float:
        """Wall clock (s) readable inside compiled code."""
        with objmode(t="float64"):
            t = time.perf_counter()
        return t

else:  # pragma: no cover - depends on the environment

    def now() -> float:
        """Wall clock (s)."""
        return time.perf_counter()


# ---------------------------------------------------------------------------------------
# Small helpers.


@jit
def top_level(
    kind: int, p: NDArray[np.float64], mass: float, levels: NDArray[np.float64], mtom: float
) -> int:
    """Index of the fastest level allowed at ``mass`` (kg); -1 if none is."""
    if mass > mtom + MASS_TOL_KG:
        return -1
    vmax = max_speed_at(kind, p, mass)
    k = -1
    for i in range(levels.size):
        if levels[i] <= vmax + SPEED_TOL_MS:
            k = i
    return k


@jit
def power_row(
    kind: int,
    p: NDArray[np.float64],
    mass: float,
    levels: NDArray[np.float64],
    mtom: float,
    out: NDArray[np.float64],
    prune_dominated: bool,
) -> int:
    """Fill ``out[k]`` with the power (W) at each level (inf if not allowed; with
    ``prune_dominated`` also inf where a faster level costs no more energy per metre).

    Returns the index of the level of least energy per metre (-1 if none is allowed).
    """
    top = top_level(kind, p, mass, levels, mtom)
    best = -1
    best_epm = INF
    for k in range(levels.size - 1, -1, -1):
        if k > top:
            out[k] = INF
            continue
        pw = power_at(kind, p, mass, levels[k])
        epm = pw / levels[k]
        if prune_dominated and epm >= best_epm:
            out[k] = INF
        else:
            out[k] = pw
        if epm < best_epm:
            best_epm = epm
            best = k
    return best


@jit
def better(m1: int, s1: int, e1: float, m2: int, s2: int, e2: float) -> bool:
    """Whether objective (m1, s1, e1) is strictly better than (m2, s2, e2)."""
    if m1 != m2:
        return m1 < m2
    if s1 != s2:
        return s1 < s2
    return e1 < e2 - ENERGY_TIE_WH


@jit
def out_of_time(t0: float, time_limit: float) -> bool:
    """Whether more than ``time_limit`` s have passed since ``t0`` (never if the limit is 0
    or less)."""
    return time_limit > 0 and now() - t0 > time_limit


# ---------------------------------------------------------------------------------------
# Evaluation of one tour (used by the annealer); same arithmetic as the evaluator.


@jit
def tour_eval(
    kind: int,
    p: NDArray[np.float64],
    dist: NDArray[np.float64],
    pay: NDArray[np.float64],
    dl: NDArray[np.float64],
    sv: NDArray[np.float64],
    levels: NDArray[np.float64],
    mtom: float,
    m0: float,
    perm: NDArray[np.int64],
    nv: int,
    lvl: NDArray[np.int64],
    used: NDArray[np.int64],
    mean_dl: float,
    acc: NDArray[np.float64],
) -> tuple[int, float, float, bool]:
    """Fly ``perm[:nv]`` (waypoint indices) at levels ``lvl`` (clipped to what each leg's
    mass allows, written to ``used``); ``acc`` is scratch for the carried mass. Returns
    (misses among visited, lateness: the sum of min(1, delay / mean_dl) over late stops,
    energy Wh, every leg flyable)."""
    nm = mass_begin(acc, m0)
    mass = mass_value(acc, nm)
    t = 0.0
    e = 0.0
    late = 0.0
    miss = 0
    prev = 0
    ok = True
    for pos in range(nv + 1):
        node = perm[pos] + 1 if pos < nv else 0
        top = top_level(kind, p, mass, levels, mtom)
        if top < 0:
            ok = False
            top = 0
        k = lvl[pos] if lvl[pos] <= top else top
        used[pos] = k
        v = levels[k]
        length = dist[prev, node]
        pw = power_at(kind, p, mass, v)
        t = t + length / v
        e = e + pw * length / v / 3600.0
        if node != 0:
            if t > dl[node]:
                miss += 1
                late += min(1.0, (t - dl[node]) / mean_dl)
            if sv[node] > 0:
                e = e + power_at(kind, p, mass, 0.0) * sv[node] / 3600.0
            t = t + sv[node]
            nm = mass_add(acc, nm, -pay[node])
            mass = mass_value(acc, nm)
        prev = node
    return miss, late, e, ok


# ---------------------------------------------------------------------------------------
# Greedy: nearest unvisited waypoint first, once per speed level.


@jit
def greedy_kernel(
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
    time_limit: float,
) -> tuple[NDArray[np.int64], int, NDArray[np.int64], int, int, float, int, bool]:
    """For each speed level L: fly to the nearest unvisited waypoint at L (or the fastest
    level the mass allows below it) as long as the drone can still get home; skip a waypoint
    that does not fit; fly home at the level of least energy. Keep the best of all L.

    When ``time_limit`` (s) runs out, the tour being built flies home from where it is (every
    stop so far kept a way home) and competes with the finished ones.

    Returns (order, visited count, levels per leg, misses, skipped, energy Wh, best L,
    cut by the time limit).
    """
    n = dist.shape[0] - 1
    nlev = levels.size
    row = np.empty(nlev)
    best_order = np.zeros(n, dtype=np.int64)
    best_lvl = np.zeros(n + 1, dtype=np.int64)
    best_nv = 0
    best_m = n + 1
    best_s = n + 1
    best_e = INF
    best_level = 0
    order = np.zeros(n, dtype=np.int64)
    lvl = np.zeros(n + 1, dtype=np.int64)
    visited = np.zeros(n + 1, dtype=np.bool_)
    cand = np.empty(n, dtype=np.int64)
    cd = np.empty(n)
    acc = np.zeros(TERMS)
    scratch = np.zeros(TERMS)
    t0 = now()
    work = 0
    next_check = CHECK_EVERY
    cut = False
    for base in range(nlev):
        if cut:
            break
        visited[:] = False
        nm = mass_begin(acc, m0)
        mass = mass_value(acc, nm)
        t = 0.0
        e = 0.0
        miss = 0
        nv = 0
        cur = 0
        while True:
            nc = 0
            for j in range(1, n + 1):
                if not visited[j]:
                    cand[nc] = j
                    cd[nc] = dist[cur, j]
                    nc += 1
            if nc == 0:
                break
            work += nc
            if work >= next_check:
                next_check = work + CHECK_EVERY
                if out_of_time(t0, time_limit):
                    cut = True
                    break
            idx = np.argsort(cd[:nc], kind="mergesort")
            chosen = -1
            top = top_level(kind, p, mass, levels, mtom)
            if top >= 0:
                k = base if base <= top else top
                v = levels[k]
                pw = power_at(kind, p, mass, v)
                ph = power_at(kind, p, mass, 0.0)
                for a in range(nc):
                    work += nlev
                    if work >= next_check:
                        next_check = work + CHECK_EVERY
                        if out_of_time(t0, time_limit):
                            cut = True
                            break
                    j = cand[idx[a]]
                    length = dist[cur, j]
                    e2 = e + pw * length / v / 3600.0
                    if sv[j] > 0:
                        e2 = e2 + ph * sv[j] / 3600.0
                    m2 = mass_after(acc, nm, -pay[j], scratch)
                    kr = power_row(kind, p, m2, levels, mtom, row, False)
                    if kr < 0:
                        continue
                    back = dist[j, 0]
                    e_home = row[kr] * back / levels[kr] / 3600.0
                    if e2 + e_home <= budget + ENERGY_TOL_WH:
                        chosen = j
                        t = t + length / v
                        if t > dl[j]:
                            miss += 1
                        t = t + sv[j]
                        e = e2
                        nm = mass_add(acc, nm, -pay[j])
                        mass = m2
                        order[nv] = j - 1
                        lvl[nv] = k
                        nv += 1
                        visited[j] = True
                        cur = j
                        break
            if chosen < 0 or cut:
                break
        kr = power_row(kind, p, mass, levels, mtom, row, False)
        if kr < 0:
            continue
        e = e + row[kr] * dist[cur, 0] / levels[kr] / 3600.0
        lvl[nv] = kr
        skipped = n - nv
        total_m = miss + skipped
        if e <= budget + ENERGY_TOL_WH and better(total_m, skipped, e, best_m, best_s, best_e):
            best_m = total_m
            best_s = skipped
            best_e = e
            best_nv = nv
            best_level = base
            best_order[:] = order
            best_lvl[:] = lvl
    return best_order, best_nv, best_lvl, best_m, best_s, best_e, best_level, cut


# ---------------------------------------------------------------------------------------
# Labels. A label is a row of a float64 array: (misses, time s, energy Wh, parent row,
# speed level of the leg into it, waypoint index). Integers are stored exactly as floats.

M, T, E, PAR, LVL, NODE = 0, 1, 2, 3, 4, 5
NCOL = 6


@jit
def new_pool(cap: int) -> NDArray[np.float64]:
    """A label array with room for ``cap`` rows; row 0 is the start at the depot."""
    pool = np.zeros((max(cap, 1), NCOL))
    pool[0, PAR] = -1.0
    pool[0, NODE] = -1.0
    return pool


@jit
def grow(pool: NDArray[np.float64], used: int, need: int) -> NDArray[np.float64]:
    """``pool`` with room for ``need`` more rows after ``used`` (grown by half when full)."""
    cap = pool.shape[0]
    if used + need <= cap:
        return pool
    while used + need > cap:
        cap += cap // 2 + 1
    out = np.empty((cap, pool.shape[1]))
    out[:used] = pool[:used]
    return out


@jit
def extend(
    pool: NDArray[np.float64],
    a0: int,
    a1: int,
    row: NDArray[np.float64],
    levels: NDArray[np.float64],
    length: float,
    deadline: float,
    service: float,
    hover_w: float,
    lb_home_wh: float,
    budget: float,
    cand: NDArray[np.float64],
    nc: int,
) -> int:
    """Append to ``cand`` (from row ``nc``) every label ``pool[a0:a1]`` extended by one leg of
    ``length`` m at each level with finite power ``row[k]`` (W), arriving against
    ``deadline`` (s), hovering ``service`` s at ``hover_w`` W. Candidates whose energy plus
    ``lb_home_wh`` exceeds the budget are dropped. ``cand`` must have room. Returns the new
    candidate count."""
    return extend_cols(
        pool[:, T],
        pool[:, E],
        pool[:, M],
        a0,
        a1,
        row,
        levels,
        length,
        deadline,
        service,
        hover_w,
        lb_home_wh,
        budget,
        cand,
        nc,
    )


@jit
def extend_cols(
    ts: NDArray[np.float64],
    es: NDArray[np.float64],
    ms: NDArray[Any],
    a0: int,
    a1: int,
    row: NDArray[np.float64],
    levels: NDArray[np.float64],
    length: float,
    deadline: float,
    service: float,
    hover_w: float,
    lb_home_wh: float,
    budget: float,
    cand: NDArray[np.float64],
    nc: int,
) -> int:
    """:func:`extend` for labels held as columns: times ``ts`` (s), energies ``es`` (Wh) and
    misses ``ms`` (any number type)."""
    for a in range(a0, a1):
        for k in range(levels.size):
            pw = row[k]
            if pw == INF:
                continue
            v = levels[k]
            t2 = ts[a] + length / v
            e2 = es[a] + pw * length / v / 3600.0
            m2 = float(ms[a])
            if t2 > deadline:
                m2 += 1.0
            if service > 0:
                e2 = e2 + hover_w * service / 3600.0
            t2 = t2 + service
            if e2 + lb_home_wh > budget + ENERGY_TOL_WH:
                continue
            cand[nc, M] = m2
            cand[nc, T] = t2
            cand[nc, E] = e2
            cand[nc, PAR] = a
            cand[nc, LVL] = k
            nc += 1
    return nc


@jit
def pareto_keep(cand: NDArray[np.float64], nc: int, n_miss: int) -> NDArray[np.int64]:
    """Rows of the non-dominated labels among ``cand[:nc]`` by (misses, time, energy)."""
    order = np.argsort(cand[:nc, T], kind="mergesort")
    # Within runs of equal time, order by (energy, misses) so that dominators come first.
    i = 0
    while i < nc:
        j = i + 1
        while j < nc and cand[order[j], T] == cand[order[i], T]:
            j += 1
        for a in range(i + 1, j):
            x = order[a]
            b = a - 1
            while b >= i and (
                cand[order[b], E] > cand[x, E]
                or (cand[order[b], E] == cand[x, E] and cand[order[b], M] > cand[x, M])
            ):
                order[b + 1] = order[b]
                b -= 1
            order[b + 1] = x
        i = j
    best_e = np.full(n_miss + 2, INF)
    keep = np.empty(nc, dtype=np.int64)
    nk = 0
    for a in range(nc):
        x = order[a]
        m = int(cand[x, M])
        lim = INF
        for q in range(min(m, n_miss + 1) + 1):
            lim = min(lim, best_e[q])
        if lim <= cand[x, E]:
            continue
        keep[nk] = x
        nk += 1
        best_e[m] = min(best_e[m], cand[x, E])
    return keep[:nk]


@jit
def store(
    pool: NDArray[np.float64],
    used: int,
    cand: NDArray[np.float64],
    keep: NDArray[np.int64],
    node: int,
) -> tuple[NDArray[np.float64], int]:
    """Append the candidate rows ``keep`` to the pool as labels at waypoint ``node``."""
    pool = grow(pool, used, keep.size)
    for x in keep:
        for c in range(NODE):
            pool[used, c] = cand[x, c]
        pool[used, NODE] = node
        used += 1
    return pool, used


@jit
def trace_back(
    pool: NDArray[np.float64], a: int, order: NDArray[np.int64], lvl: NDArray[np.int64]
) -> int:
    """Fill ``order`` and ``lvl`` with the waypoints and leg levels that led to label ``a``;
    returns how many waypoints."""
    nv = 0
    x = a
    while x > 0:
        nv += 1
        x = int(pool[x, PAR])
    x = a
    for d in range(nv - 1, -1, -1):
        order[d] = int(pool[x, NODE])
        lvl[d] = int(pool[x, LVL])
        x = int(pool[x, PAR])
    return nv


@jit
def home_bound_wh(
    kind: int,
    p: NDArray[np.float64],
    mass_kg: float,
    levels: NDArray[np.float64],
    mtom: float,
    length: float,
    row: NDArray[np.float64],
) -> tuple[float, int]:
    """Least energy (Wh) to fly ``length`` m at ``mass_kg`` over the allowed levels, and
    that level (inf and -1 if none is allowed)."""
    kr = power_row(kind, p, mass_kg, levels, mtom, row, False)
    if kr < 0:
        return INF, -1
    return row[kr] * length / levels[kr] / 3600.0, kr


# ---------------------------------------------------------------------------------------
# Best speed levels for a fixed order: a label-setting DP along the chain.


@jit
def speeds_kernel(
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
    order: NDArray[np.int64],
    nv: int,
    time_limit: float,
) -> tuple[bool, int, float, NDArray[np.int64], int, bool]:
    """Levels for the legs of ``order[:nv]`` that minimize (misses, energy) within budget.

    Labels (misses, time, energy) after each stop are kept Pareto-optimal; speeds slower
    than a level that is faster and no more costly per metre are never tried. A label is
    dropped when even flying straight home from it at the least energy per metre of the
    lightest mass still to come breaks the budget. Returns (found, misses among visited,
    energy Wh, levels per leg, labels created, cut by ``time_limit``); a cut run has found
    nothing.
    """
    n = dist.shape[0] - 1
    nlev = levels.size
    row = np.empty(nlev)
    scratch = np.empty(nlev)
    pool = new_pool(64)
    cand = np.empty((4 * nlev, NCOL))
    off = np.zeros(nv + 2, dtype=np.int64)  # step s holds labels [off[s], off[s + 1])
    off[1] = 1
    used = 1
    created = 1
    acc = np.zeros(TERMS)
    scratch = np.zeros(TERMS)
    nm = mass_begin(acc, m0)
    mass = mass_value(acc, nm)
    prev = 0
    out = np.zeros(nv + 1, dtype=np.int64)
    t0 = now()
    work = 0
    next_check = CHECK_EVERY
    for s in range(nv):
        work += 1 + off[s + 1] - off[s] + nv - s
        if work >= next_check:
            next_check = work + CHECK_EVERY
            if out_of_time(t0, time_limit):
                return False, 0, INF, out, created, True
        node = order[s] + 1
        power_row(kind, p, mass, levels, mtom, row, True)
        ph = power_at(kind, p, mass, 0.0)
        nm = mass_add(acc, nm, -pay[node])
        m_next = mass_value(acc, nm)
        # the rest of the flight may drop more parcels: the lightest mass ahead
        nl = mass_copy(acc, nm, scratch)
        for q in range(s + 1, nv):
            if pay[order[q] + 1] > 0:
                nl = mass_add(scratch, nl, -pay[order[q] + 1])
        m_lb = mass_value(scratch, nl)
        lb_home, kb = home_bound_wh(kind, p, m_lb, levels, mtom, dist[node, 0], scratch)
        if kb < 0:
            lb_home, kb = home_bound_wh(kind, p, m_next, levels, mtom, dist[node, 0], scratch)
        cand = grow(cand, 0, (off[s + 1] - off[s]) * nlev)
        nc = extend(
            pool,
            off[s],
            off[s + 1],
            row,
            levels,
            dist[prev, node],
            dl[node],
            sv[node],
            ph,
            lb_home,
            budget,
            cand,
            0,
        )
        created += nc
        keep = pareto_keep(cand, nc, n)
        if keep.size == 0:
            return False, 0, INF, out, created, False
        pool, used = store(pool, used, cand, keep, order[s])
        off[s + 2] = used
        mass = m_next
        prev = node
    e_home, kr = home_bound_wh(kind, p, mass, levels, mtom, dist[prev, 0], row)
    best = -1
    bm = n + 1
    be = INF
    for a in range(off[nv], off[nv + 1]):
        e_tot = pool[a, E] + e_home
        m = int(pool[a, M])
        if e_tot <= budget + ENERGY_TOL_WH and (m < bm or (m == bm and e_tot < be)):
            best = a
            bm = m
            be = e_tot
    if best < 0:
        return False, 0, INF, out, created, False
    trace_back(pool, best, np.empty(nv, dtype=np.int64), out)
    out[nv] = kr
    return True, bm, be, out, created, False


# ---------------------------------------------------------------------------------------
# Simulated annealing over order, skips and per-leg speed levels.


@jit
def _rand(state: NDArray[np.int64]) -> float:
    """Park-Miller minimal standard generator: uniform in (0, 1); same stream everywhere."""
    state[0] = (state[0] * 48271) % 2147483647
    return state[0] / 2147483647.0


@jit
def _randint(state: NDArray[np.int64], n: int) -> int:
    """Uniform integer in [0, n)."""
    r = int(_rand(state) * n)
    return r if r < n else n - 1


@jit
def _cost(miss: int, late: float, e: float, ok: bool, n: int, nv: int, budget: float) -> float:
    """The annealer's guiding cost (see :func:`anneal_kernel`)."""
    c = miss + 0.5 * (n - nv) + 0.3 * late + 1.0 * e / budget
    if not ok or e > budget + ENERGY_TOL_WH:
        c += 10.0 + 10.0 * max(e - budget, 0.0) / budget
    return c


@jit
def anneal_kernel(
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
    perm0: NDArray[np.int64],
    nv0: int,
    lvl0: NDArray[np.int64],
    iterations: int,
    t_start: float,
    t_end: float,
    seed: int,
    time_limit: float,
) -> tuple[NDArray[np.int64], int, NDArray[np.int64], int, int, float, int, int]:
    """Anneal from (perm0[:nv0], lvl0). Cost = misses + 0.5 skipped + 0.3 lateness
    + energy / budget, plus 10 + 10 x excess / budget when over budget; lateness sums
    min(1, delay / mean deadline) over late stops, so a late visit costs less than a skip.
    Moves: swap, insert, 2-opt reversal, skip, unskip (at the best of up to 6 places),
    exchange of a visited and a skipped waypoint, speed level change.

    Returns (best perm, best visited count, best levels, misses, skipped, energy Wh,
    iterations run, moves accepted). The best is kept by the true objective among feasible
    tours only.
    """
    n = dist.shape[0] - 1
    nlev = levels.size
    state = np.zeros(1, dtype=np.int64)
    state[0] = (seed % 2147483646) + 1
    mean_dl = 0.0
    for j in range(1, n + 1):
        mean_dl += dl[j]
    mean_dl = max(mean_dl / n, 1.0)
    perm = perm0.copy()
    lvl = lvl0.copy()
    nv = nv0
    used = np.zeros(n + 1, dtype=np.int64)
    cperm = perm.copy()
    clvl = lvl.copy()
    tperm = perm.copy()
    tlvl = lvl.copy()

    acc = np.zeros(TERMS)
    miss, late, e, ok = tour_eval(
        kind, p, dist, pay, dl, sv, levels, mtom, m0, perm, nv, lvl, used, mean_dl, acc
    )
    lvl[: nv + 1] = used[: nv + 1]

    cost = _cost(miss, late, e, ok, n, nv, budget)
    best_perm = perm.copy()
    best_lvl = lvl.copy()
    best_nv = nv
    best_m = n + 1
    best_s = n + 1
    best_e = INF
    if ok and e <= budget + ENERGY_TOL_WH:
        best_m = miss + n - nv
        best_s = n - nv
        best_e = e
    temp = t_start
    alpha = (t_end / t_start) ** (1.0 / max(iterations, 1))
    accepted = 0
    start_clock = now()
    work = 0
    next_check = 0
    it = 0
    for step in range(iterations):
        it = step
        work += nv + 1
        if work >= next_check:
            next_check = work + CHECK_EVERY
            if out_of_time(start_clock, time_limit):
                break
        cperm[:] = perm
        clvl[:] = lvl
        cnv = nv
        move = _randint(state, 7)
        if move == 0 and cnv >= 2:  # swap
            a = _randint(state, cnv)
            b = _randint(state, cnv)
            cperm[a], cperm[b] = cperm[b], cperm[a]
        elif move == 1 and cnv >= 2:  # insert
            a = _randint(state, cnv)
            b = _randint(state, cnv)
            x = cperm[a]
            if a < b:
                for q in range(a, b):
                    cperm[q] = cperm[q + 1]
            else:
                for q in range(a, b, -1):
                    cperm[q] = cperm[q - 1]
            cperm[b] = x
        elif move == 2 and cnv >= 3:  # 2-opt: reverse a segment
            a = _randint(state, cnv)
            b = _randint(state, cnv)
            if a > b:
                a, b = b, a
            while a < b:
                cperm[a], cperm[b] = cperm[b], cperm[a]
                a += 1
                b -= 1
        elif move == 3 and cnv >= 1:  # skip: move a visited waypoint to the skipped part
            a = _randint(state, cnv)
            x = cperm[a]
            for q in range(a, cnv - 1):
                cperm[q] = cperm[q + 1]
            cperm[cnv - 1] = x
            for q in range(a, cnv):
                clvl[q] = clvl[q + 1]
            cnv -= 1
        elif move == 4 and cnv < n:  # unskip: insert a skipped waypoint at its best of <= 6 places
            a = cnv + _randint(state, n - cnv)
            x = cperm[a]
            cperm[a] = cperm[cnv]
            cperm[cnv] = x
            clvl[cnv + 1] = clvl[cnv]
            clvl[cnv] = nlev - 1
            cnv += 1
            ntry = cnv if cnv <= 6 else 6
            best_b = cnv - 1
            best_c = INF
            for tr in range(ntry):
                b = tr if cnv <= 6 else _randint(state, cnv)
                tperm[:] = cperm
                tlvl[:] = clvl
                for q in range(cnv - 1, b, -1):
                    tperm[q] = tperm[q - 1]
                    tlvl[q] = tlvl[q - 1]
                tperm[b] = x
                tlvl[b] = nlev - 1
                tm, tl, te, tok = tour_eval(
                    kind,
                    p,
                    dist,
                    pay,
                    dl,
                    sv,
                    levels,
                    mtom,
                    m0,
                    tperm,
                    cnv,
                    tlvl,
                    used,
                    mean_dl,
                    acc,
                )
                tc = _cost(tm, tl, te, tok, n, cnv, budget)
                if tc < best_c:
                    best_c = tc
                    best_b = b
            for q in range(cnv - 1, best_b, -1):
                cperm[q] = cperm[q - 1]
                clvl[q] = clvl[q - 1]
            cperm[best_b] = x
            clvl[best_b] = nlev - 1
        elif move == 5 and 0 < cnv < n:  # exchange a visited and a skipped waypoint
            a = _randint(state, cnv)
            b = cnv + _randint(state, n - cnv)
            cperm[a], cperm[b] = cperm[b], cperm[a]
        else:  # speed level of one leg
            a = _randint(state, cnv + 1)
            if _rand(state) < 0.5:
                clvl[a] = _randint(state, nlev)
            elif _rand(state) < 0.5:
                clvl[a] = min(clvl[a] + 1, nlev - 1)
            else:
                clvl[a] = max(clvl[a] - 1, 0)
        cm, cl, ce, cok = tour_eval(
            kind, p, dist, pay, dl, sv, levels, mtom, m0, cperm, cnv, clvl, used, mean_dl, acc
        )
        clvl[: cnv + 1] = used[: cnv + 1]
        ccost = _cost(cm, cl, ce, cok, n, cnv, budget)
        feas = cok and ce <= budget + ENERGY_TOL_WH
        delta = ccost - cost
        if delta <= 0 or _rand(state) < np.exp(-delta / temp):
            perm[:] = cperm
            lvl[:] = clvl
            nv = cnv
            cost = ccost
            accepted += 1
            if feas and better(cm + n - cnv, n - cnv, ce, best_m, best_s, best_e):
                best_m = cm + n - cnv
                best_s = n - cnv
                best_e = ce
                best_perm[:] = perm
                best_lvl[:] = lvl
                best_nv = nv
        temp *= alpha
    return best_perm, best_nv, best_lvl, best_m, best_s, best_e, it + 1, accepted


# ---------------------------------------------------------------------------------------
# Brute force: every ordered subset, each with its best speeds (labels along the prefix).


@jit
def brute_kernel(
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
    time_limit: float,
) -> tuple[bool, NDArray[np.int64], int, NDArray[np.int64], int, int, float, int]:
    """Depth-first enumeration of every visiting sequence (every permutation of every
    subset), carrying the Pareto labels of each prefix so that each sequence gets its best
    per-leg speeds; each prefix is closed by flying home at least energy. Only labels over
    the energy budget are cut.

    Returns (completed, order, visited count, levels per leg, misses, skipped, energy Wh,
    sequences closed).
    """
    n = dist.shape[0] - 1
    nlev = levels.size
    row = np.empty(nlev)
    pool = new_pool(1024)
    cand = np.empty((1024 * nlev, NCOL))
    off = np.zeros(n + 2, dtype=np.int64)  # depth d holds labels [off[d], off[d + 1])
    off[1] = 1
    path = np.zeros(n + 1, dtype=np.int64)  # path[d]: node at depth d (path[0] = depot)
    nxt = np.zeros(n + 2, dtype=np.int64)  # next node to try at each depth
    massd = np.zeros(n + 2)
    accs = np.zeros((n + 2, TERMS))  # the carried mass at each depth, as exact partials
    nterms = np.zeros(n + 2, dtype=np.int64)
    inpath = np.zeros(n + 1, dtype=np.bool_)
    nterms[0] = mass_begin(accs[0], m0)
    massd[0] = mass_value(accs[0], nterms[0])
    best_m = n
    best_s = n
    best_e = 0.0
    best_nv = 0
    best_order = np.zeros(n, dtype=np.int64)
    best_lvl = np.zeros(n + 1, dtype=np.int64)
    kr0 = power_row(kind, p, m0, levels, mtom, row, False)
    best_lvl[0] = kr0 if kr0 >= 0 else 0
    closed = 1
    depth = 0
    nxt[0] = 1
    t0 = now()
    steps = 0
    completed = True
    while depth >= 0:
        steps += 1
        if (steps & 255) == 0 and out_of_time(t0, time_limit):
            completed = False
            break
        j = nxt[depth]
        while j <= n and inpath[j]:
            j += 1
        if j > n:
            depth -= 1
            if depth >= 0:
                inpath[path[depth + 1]] = False
            continue
        nxt[depth] = j + 1
        mass = massd[depth]
        power_row(kind, p, mass, levels, mtom, row, True)
        ph = power_at(kind, p, mass, 0.0)
        a0 = off[depth]
        a1 = off[depth + 1]
        cand = grow(cand, 0, (a1 - a0) * nlev)
        nc = extend(
            pool, a0, a1, row, levels, dist[path[depth], j], dl[j], sv[j], ph, 0.0, budget, cand, 0
        )
        if nc == 0:
            continue
        keep = pareto_keep(cand, nc, n)
        pool, used = store(pool, a1, cand, keep, j - 1)
        depth += 1
        path[depth] = j
        inpath[j] = True
        c = mass_copy(accs[depth - 1], nterms[depth - 1], accs[depth])
        nterms[depth] = mass_add(accs[depth], c, -pay[j])
        massd[depth] = mass_value(accs[depth], nterms[depth])
        off[depth + 1] = used
        nxt[depth] = 1
        closed += 1
        e_home, kr = home_bound_wh(kind, p, massd[depth], levels, mtom, dist[j, 0], row)
        skipped = n - depth
        for a in range(a1, used):
            e_tot = pool[a, E] + e_home
            m = int(pool[a, M]) + skipped
            if e_tot <= budget + ENERGY_TOL_WH and better(
                m, skipped, e_tot, best_m, best_s, best_e
            ):
                best_m = m
                best_s = skipped
                best_e = e_tot
                best_nv = trace_back(pool, a, best_order, best_lvl)
                best_lvl[depth] = kr
    return completed, best_order, best_nv, best_lvl, best_m, best_s, best_e, closed


# ---------------------------------------------------------------------------------------
# Exact: label-setting dynamic programming over (visited set, last waypoint).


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
    labels stored, labels created). Status: 0 proven and improved on the incumbent,
    1 proven and the incumbent is optimal, 2 stopped by the time limit, 3 stopped by the
    label limit. With status 2 or 3 the plan returned (if any) is the best found.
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
    status = 0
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
            status = 2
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
                    status = 2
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
                    status = 3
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
            if status != 0:
                break
        if status != 0:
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
    if status == 0 and best_label == -2:
        status = 1
    return status, order, nv, lvls, best_m, best_s, best_e, used, created
