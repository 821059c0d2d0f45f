"""Compiled kernels shared by the solvers (numba, with a pure-Python fallback).

Conventions shared by every kernel:

- node 0 is the depot, node ``i + 1`` is waypoint ``i``; ``dist`` is the (n+1, n+1)
  distance matrix (m); ``pay``, ``dl`` and ``sv`` hold payload (kg), deadline (s) and
  service time (s) per node (index 0 unused);
- ``levels`` are the quantized speeds (m/s, increasing); a leg flies at one level;
- a leg's energy is ``P(mass, v) * l / v / 3600`` Wh and a service hover
  ``P(mass, 0) * s / 3600`` Wh, computed with the same expressions, in the same order, as
  :func:`uavplan.schedule.evaluate`, so a kernel's figures equal the evaluator's.
- labels are (misses, time, energy): a label dominates another at the same state when it is
  no worse in all three.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import HAVE_NUMBA, jit
from uavplan.power.kernel import max_speed_at, power_at

INF = np.inf
E_TOL = 1e-9
"""Energy tolerance (Wh), the same as the evaluator's."""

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
    if mass > mtom + 1e-12:
        return -1
    vmax = max_speed_at(kind, p, mass)
    k = -1
    for i in range(levels.size):
        if levels[i] <= vmax + 1e-9:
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
def pareto_keep(
    cm: NDArray[np.int64], ct: NDArray[np.float64], ce: NDArray[np.float64], nc: int, n_miss: int
) -> NDArray[np.int64]:
    """Indices of the non-dominated labels among the first ``nc`` (misses, time, energy)."""
    order = np.argsort(ct[:nc], kind="mergesort")
    # Within runs of equal time, order by (energy, misses) so that dominators come first.
    i = 0
    while i < nc:
        j = i + 1
        while j < nc and ct[order[j]] == ct[order[i]]:
            j += 1
        for a in range(i + 1, j):
            x = order[a]
            b = a - 1
            while b >= i and (
                ce[order[b]] > ce[x] or (ce[order[b]] == ce[x] and cm[order[b]] > cm[x])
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
        m = cm[x]
        lim = INF
        for q in range(min(m, n_miss + 1) + 1):
            lim = min(lim, best_e[q])
        if lim <= ce[x]:
            continue
        keep[nk] = x
        nk += 1
        best_e[m] = min(best_e[m], ce[x])
    return keep[:nk]


@jit
def better(m1: int, s1: int, e1: float, m2: int, s2: int, e2: float) -> bool:
    """Whether objective (m1, s1, e1) is strictly better than (m2, s2, e2)."""
    if m1 != m2:
        return m1 < m2
    if s1 != s2:
        return s1 < s2
    return e1 < e2 - 1e-12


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
) -> tuple[int, float, float, bool]:
    """Fly ``perm[:nv]`` (waypoint indices) at levels ``lvl`` (clipped to what each leg's
    mass allows, written to ``used``). Returns (misses among visited, lateness: the sum of
    min(1, delay / mean_dl) over late stops, energy Wh, every leg flyable)."""
    mass = m0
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
            mass = mass - pay[node]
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
) -> tuple[NDArray[np.int64], int, NDArray[np.int64], int, int, float, int]:
    """For each speed level L: fly to the nearest unvisited waypoint at L (or the fastest
    level the mass allows below it) as long as the drone can still get home; skip a waypoint
    that does not fit; fly home at the level of least energy. Keep the best of all L.

    Returns (order, visited count, levels per leg, misses, skipped, energy Wh, best L).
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
    for base in range(nlev):
        visited[:] = False
        mass = m0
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
            idx = np.argsort(cd[:nc], kind="mergesort")
            chosen = -1
            top = top_level(kind, p, mass, levels, mtom)
            if top >= 0:
                k = base if base <= top else top
                v = levels[k]
                pw = power_at(kind, p, mass, v)
                ph = power_at(kind, p, mass, 0.0)
                for a in range(nc):
                    j = cand[idx[a]]
                    length = dist[cur, j]
                    e2 = e + pw * length / v / 3600.0
                    if sv[j] > 0:
                        e2 = e2 + ph * sv[j] / 3600.0
                    m2 = mass - pay[j]
                    kr = power_row(kind, p, m2, levels, mtom, row, False)
                    if kr < 0:
                        continue
                    back = dist[j, 0]
                    e_home = row[kr] * back / levels[kr] / 3600.0
                    if e2 + e_home <= budget + E_TOL:
                        chosen = j
                        t = t + length / v
                        if t > dl[j]:
                            miss += 1
                        t = t + sv[j]
                        e = e2
                        mass = m2
                        order[nv] = j - 1
                        lvl[nv] = k
                        nv += 1
                        visited[j] = True
                        cur = j
                        break
            if chosen < 0:
                break
        kr = power_row(kind, p, mass, levels, mtom, row, False)
        if kr < 0:
            continue
        e = e + row[kr] * dist[cur, 0] / levels[kr] / 3600.0
        lvl[nv] = kr
        skipped = n - nv
        total_m = miss + skipped
        if e <= budget + E_TOL and better(total_m, skipped, e, best_m, best_s, best_e):
            best_m = total_m
            best_s = skipped
            best_e = e
            best_nv = nv
            best_level = base
            best_order[:] = order
            best_lvl[:] = lvl
    return best_order, best_nv, best_lvl, best_m, best_s, best_e, best_level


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
) -> tuple[bool, int, float, NDArray[np.int64], int]:
    """Levels for the legs of ``order[:nv]`` that minimize (misses, energy) within budget.

    Labels (misses, time, energy) after each stop are kept Pareto-optimal; speeds slower
    than a level that is faster and no more costly per metre are never tried. Returns
    (found, misses among visited, energy Wh, levels per leg, labels created).
    """
    n = dist.shape[0] - 1
    nlev = levels.size
    row = np.empty(nlev)
    # Lightest mass reachable from each position on: for the energy bound home.
    # Labels of all steps live in one pool; step s occupies [off[s], off[s + 1]).
    cap = 64
    lm = np.zeros(cap, dtype=np.int64)
    lt = np.zeros(cap)
    le = np.zeros(cap)
    lpar = np.full(cap, -1, dtype=np.int64)
    llv = np.zeros(cap, dtype=np.int64)
    off = np.zeros(nv + 2, dtype=np.int64)
    used = 1  # label 0: at the depot, t = 0, e = 0
    off[1] = 1
    mass = m0
    # Lower bound on the energy to get home from each stop: direct, at the least energy per
    # metre over the lightest mass the rest of the flight can reach.
    created = 1
    prev = 0
    for s in range(nv):
        node = order[s] + 1
        power_row(kind, p, mass, levels, mtom, row, True)
        ph = power_at(kind, p, mass, 0.0)
        length = dist[prev, node]
        m_next = mass - pay[node]
        kr = power_row(kind, p, m_next, levels, mtom, np.empty(nlev), False)
        lb_home = INF
        if kr >= 0:
            lb_home = power_at(kind, p, m_next, levels[kr]) * dist[node, 0] / levels[kr] / 3600.0
            # the rest of the flight may drop more parcels: bound with the empty-most mass
            m_lb = m_next
            for q in range(s + 1, nv):
                if pay[order[q] + 1] > 0:
                    m_lb = m_lb - pay[order[q] + 1]
            kb = power_row(kind, p, m_lb, levels, mtom, np.empty(nlev), False)
            if kb >= 0:
                lb_home = power_at(kind, p, m_lb, levels[kb]) * dist[node, 0] / levels[kb] / 3600.0
        a0 = off[s]
        a1 = off[s + 1]
        ncand = (a1 - a0) * nlev
        cm = np.empty(ncand, dtype=np.int64)
        ct = np.empty(ncand)
        ce = np.empty(ncand)
        cp = np.empty(ncand, dtype=np.int64)
        ck = np.empty(ncand, dtype=np.int64)
        nc = 0
        for a in range(a0, a1):
            for k in range(nlev):
                pw = row[k]
                if pw == INF:
                    continue
                v = levels[k]
                t2 = lt[a] + length / v
                e2 = le[a] + pw * length / v / 3600.0
                m2 = lm[a]
                if t2 > dl[node]:
                    m2 += 1
                if sv[node] > 0:
                    e2 = e2 + ph * sv[node] / 3600.0
                t2 = t2 + sv[node]
                if e2 + lb_home > budget + E_TOL:
                    continue
                cm[nc] = m2
                ct[nc] = t2
                ce[nc] = e2
                cp[nc] = a
                ck[nc] = k
                nc += 1
        keep = pareto_keep(cm, ct, ce, nc, n)
        created += nc
        if used + keep.size > cap:
            while used + keep.size > cap:
                cap *= 2
            lm2 = np.zeros(cap, dtype=np.int64)
            lt2 = np.zeros(cap)
            le2 = np.zeros(cap)
            lp2 = np.full(cap, -1, dtype=np.int64)
            lk2 = np.zeros(cap, dtype=np.int64)
            lm2[:used] = lm[:used]
            lt2[:used] = lt[:used]
            le2[:used] = le[:used]
            lp2[:used] = lpar[:used]
            lk2[:used] = llv[:used]
            lm, lt, le, lpar, llv = lm2, lt2, le2, lp2, lk2
        for x in keep:
            lm[used] = cm[x]
            lt[used] = ct[x]
            le[used] = ce[x]
            lpar[used] = cp[x]
            llv[used] = ck[x]
            used += 1
        off[s + 2] = used
        mass = m_next
        prev = node
        if keep.size == 0:
            return False, 0, INF, np.zeros(nv + 1, dtype=np.int64), created
    kr = power_row(kind, p, mass, levels, mtom, row, False)
    out = np.zeros(nv + 1, dtype=np.int64)
    if kr < 0:
        return False, 0, INF, out, created
    back = dist[prev, 0]
    e_home = row[kr] * back / levels[kr] / 3600.0
    best = -1
    bm = n + 1
    be = INF
    for a in range(off[nv], off[nv + 1]):
        e_tot = le[a] + e_home
        if e_tot <= budget + E_TOL and (lm[a] < bm or (lm[a] == bm and e_tot < be)):
            best = a
            bm = lm[a]
            be = e_tot
    if best < 0:
        return False, 0, INF, out, created
    out[nv] = kr
    a = best
    for s in range(nv - 1, -1, -1):
        out[s] = llv[a]
        a = lpar[a]
    return True, bm, be, out, created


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
    if not ok or e > budget + E_TOL:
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

    miss, late, e, ok = tour_eval(
        kind, p, dist, pay, dl, sv, levels, mtom, m0, perm, nv, lvl, used, mean_dl
    )
    lvl[: nv + 1] = used[: nv + 1]

    cost = _cost(miss, late, e, ok, n, nv, budget)
    best_perm = perm.copy()
    best_lvl = lvl.copy()
    best_nv = nv
    best_m = n + 1
    best_s = n + 1
    best_e = INF
    if ok and e <= budget + E_TOL:
        best_m = miss + n - nv
        best_s = n - nv
        best_e = e
    temp = t_start
    alpha = (t_end / t_start) ** (1.0 / max(iterations, 1))
    accepted = 0
    start_clock = now()
    it = 0
    for it in range(iterations):
        if (it & 255) == 0 and time_limit > 0 and now() - start_clock > time_limit:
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
                    kind, p, dist, pay, dl, sv, levels, mtom, m0, tperm, cnv, tlvl, used, mean_dl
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
            kind, p, dist, pay, dl, sv, levels, mtom, m0, cperm, cnv, clvl, used, mean_dl
        )
        clvl[: cnv + 1] = used[: cnv + 1]
        ccost = _cost(cm, cl, ce, cok, n, cnv, budget)
        feas = cok and ce <= budget + E_TOL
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
    per-leg speeds; each prefix is closed by flying home at least energy.

    Returns (completed, order, visited count, levels per leg, misses, skipped, energy Wh,
    sequences closed).
    """
    n = dist.shape[0] - 1
    nlev = levels.size
    row = np.empty(nlev)
    cap = 1024
    lm = np.zeros(cap, dtype=np.int64)
    lt = np.zeros(cap)
    le = np.zeros(cap)
    lpar = np.full(cap, -1, dtype=np.int64)
    llv = np.zeros(cap, dtype=np.int64)
    off = np.zeros(n + 2, dtype=np.int64)
    off[0] = 0
    off[1] = 1  # the depot label
    path = np.zeros(n + 1, dtype=np.int64)  # path[d]: node at depth d (path[0] = depot)
    nxt = np.zeros(n + 2, dtype=np.int64)  # next candidate node to try at each depth
    massd = np.zeros(n + 2)
    inpath = np.zeros(n + 1, dtype=np.bool_)
    massd[0] = m0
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
    completed = True
    cm = np.empty(cap * nlev, dtype=np.int64)
    ct = np.empty(cap * nlev)
    ce = np.empty(cap * nlev)
    cp = np.empty(cap * nlev, dtype=np.int64)
    ck = np.empty(cap * nlev, dtype=np.int64)
    while depth >= 0:
        if (closed & 1023) == 0 and time_limit > 0 and now() - t0 > time_limit:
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
        # extend the labels of depth `depth` by the leg path[depth] -> j
        mass = massd[depth]
        prev = path[depth]
        power_row(kind, p, mass, levels, mtom, row, True)
        ph = power_at(kind, p, mass, 0.0)
        length = dist[prev, j]
        m_next = mass - pay[j]
        a0 = off[depth]
        a1 = off[depth + 1]
        need = (a1 - a0) * nlev
        if need > cm.size:
            cm = np.empty(need, dtype=np.int64)
            ct = np.empty(need)
            ce = np.empty(need)
            cp = np.empty(need, dtype=np.int64)
            ck = np.empty(need, dtype=np.int64)
        nc = 0
        for a in range(a0, a1):
            for k in range(nlev):
                pw = row[k]
                if pw == INF:
                    continue
                v = levels[k]
                t2 = lt[a] + length / v
                e2 = le[a] + pw * length / v / 3600.0
                m2 = lm[a]
                if t2 > dl[j]:
                    m2 += 1
                if sv[j] > 0:
                    e2 = e2 + ph * sv[j] / 3600.0
                t2 = t2 + sv[j]
                if e2 > budget + E_TOL:
                    continue
                cm[nc] = m2
                ct[nc] = t2
                ce[nc] = e2
                cp[nc] = a
                ck[nc] = k
                nc += 1
        if nc == 0:
            continue
        keep = pareto_keep(cm, ct, ce, nc, n)
        used = a1
        if used + keep.size > cap:
            while used + keep.size > cap:
                cap *= 2
            lm2 = np.zeros(cap, dtype=np.int64)
            lt2 = np.zeros(cap)
            le2 = np.zeros(cap)
            lp2 = np.full(cap, -1, dtype=np.int64)
            lk2 = np.zeros(cap, dtype=np.int64)
            lm2[:used] = lm[:used]
            lt2[:used] = lt[:used]
            le2[:used] = le[:used]
            lp2[:used] = lpar[:used]
            lk2[:used] = llv[:used]
            lm, lt, le, lpar, llv = lm2, lt2, le2, lp2, lk2
        for x in keep:
            lm[used] = cm[x]
            lt[used] = ct[x]
            le[used] = ce[x]
            lpar[used] = cp[x]
            llv[used] = ck[x]
            used += 1
        depth += 1
        path[depth] = j
        inpath[j] = True
        massd[depth] = m_next
        off[depth + 1] = used
        nxt[depth] = 1
        # close this sequence: fly home at least energy
        kr = power_row(kind, p, m_next, levels, mtom, row, False)
        closed += 1
        if kr >= 0:
            e_home = row[kr] * dist[j, 0] / levels[kr] / 3600.0
            skipped = n - depth
            for a in range(off[depth], used):
                e_tot = le[a] + e_home
                if e_tot <= budget + E_TOL and better(
                    lm[a] + skipped, skipped, e_tot, best_m, best_s, best_e
                ):
                    best_m = lm[a] + skipped
                    best_s = skipped
                    best_e = e_tot
                    best_nv = depth
                    best_lvl[depth] = kr
                    x = a
                    for d in range(depth, 0, -1):
                        best_order[d - 1] = path[d] - 1
                        best_lvl[d - 1] = llv[x]
                        x = lpar[x]
    return completed, best_order, best_nv, best_lvl, best_m, best_s, best_e, closed


# ---------------------------------------------------------------------------------------
# Exact: label-setting dynamic programming over (visited set, last waypoint).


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

    Returns (status, order, visited count, levels per leg, misses, skipped, energy Wh,
    labels stored, labels created). Status: 0 proven and improved on the incumbent,
    1 proven and the incumbent is optimal, 2 stopped by the time limit, 3 stopped by the
    label limit. With status 2 or 3 the plan returned (if any) is the best found.
    """
    n = dist.shape[0] - 1
    ns = 1 << n
    nlev = levels.size
    vtop = levels[nlev - 1]
    mass = np.empty(ns)
    mass[0] = m0
    deliv_total = 0.0
    for j in range(1, n + 1):
        if pay[j] > 0:
            deliv_total += pay[j]
    drem = np.empty(ns)  # parcels still to deliver after visiting S (kg)
    drem[0] = deliv_total
    bitidx = np.empty(ns, dtype=np.int64)
    for s in range(1, ns):
        low = s & (-s)
        b = 0
        while (1 << b) != low:
            b += 1
        bitidx[s] = b
        mass[s] = mass[s ^ low] - pay[b + 1]
        drem[s] = drem[s ^ low] - (pay[b + 1] if pay[b + 1] > 0 else 0.0)
    # power tables per visited set: flight levels (dominated ones removed), hover, return
    pw = np.empty((ns, nlev))
    hov = np.empty(ns)
    ret_p = np.empty(ns)
    ret_v = np.empty(ns)
    lb_epm = np.empty(ns)  # least energy per metre (J/m) over the lightest reachable mass
    row = np.empty(nlev)
    have_pickups = False
    for j in range(1, n + 1):
        if pay[j] < 0:
            have_pickups = True
    lb_empty = INF
    for s in range(ns):
        kr = power_row(kind, p, mass[s], levels, mtom, row, True)
        for k in range(nlev):
            pw[s, k] = row[k]
        hov[s] = power_at(kind, p, mass[s], 0.0)
        if kr >= 0:
            ret_p[s] = row[kr]
            ret_v[s] = levels[kr]
        else:
            ret_p[s] = INF
            ret_v[s] = 1.0
        m_lb = mass[s] - drem[s]
        if have_pickups or s == 0:
            kb = power_row(kind, p, m_lb, levels, mtom, row, False)
            val = row[kb] / levels[kb] if kb >= 0 else 0.0
            if s == 0:
                lb_empty = val
            lb_epm[s] = val
        else:
            lb_epm[s] = lb_empty
    # label pool
    cap = 1 << 12
    lm = np.zeros(cap, dtype=np.int64)
    lt = np.zeros(cap)
    le = np.zeros(cap)
    lpar = np.full(cap, -1, dtype=np.int64)
    llv = np.zeros(cap, dtype=np.int64)
    lnode = np.zeros(cap, dtype=np.int64)
    start = np.zeros(ns * n, dtype=np.int64)
    cnt = np.zeros(ns * n, dtype=np.int64)
    used = 0
    created = 0
    best_m = ub_m
    best_s = ub_s
    best_e = ub_e
    best_label = -2  # -2: the incumbent stands; >= 0: a label of the pool; -1: fly nowhere
    if better(n, n, 0.0, best_m, best_s, best_e):
        best_m = n
        best_s = n
        best_e = 0.0
        best_label = -1
    ccap = 4 * nlev
    cm = np.empty(ccap, dtype=np.int64)
    ct = np.empty(ccap)
    ce = np.empty(ccap)
    cp = np.empty(ccap, dtype=np.int64)
    ck = np.empty(ccap, dtype=np.int64)
    status = 0
    t0 = now()
    for s in range(1, ns):
        if (s & 127) == 0 and time_limit > 0 and now() - t0 > time_limit:
            status = 2
            break
        pop = 0
        x = s
        while x:
            x &= x - 1
            pop += 1
        skipped = n - pop
        for j in range(n):
            if not (s >> j) & 1:
                continue
            sp = s ^ (1 << j)
            node = j + 1
            # how many candidates at most
            if sp == 0:
                npred = 1
            else:
                npred = 0
                for i in range(n):
                    if (sp >> i) & 1:
                        npred += cnt[sp * n + i]
            if npred == 0:
                continue
            if npred * nlev > ccap:
                ccap = 2 * npred * nlev
                cm = np.empty(ccap, dtype=np.int64)
                ct = np.empty(ccap)
                ce = np.empty(ccap)
                cp = np.empty(ccap, dtype=np.int64)
                ck = np.empty(ccap, dtype=np.int64)
            lbhome = dist[node, 0] * lb_epm[s] / 3600.0
            nc = 0
            for i in range(-1, n):
                if i < 0:
                    if sp != 0:
                        continue
                    a0 = -1
                    a1 = 0
                    src = 0
                else:
                    if not (sp >> i) & 1:
                        continue
                    a0 = start[sp * n + i]
                    a1 = a0 + cnt[sp * n + i]
                    src = i + 1
                length = dist[src, node]
                for a in range(a0, a1):
                    if a < 0:
                        bm = 0
                        bt = 0.0
                        be = 0.0
                    else:
                        bm = lm[a]
                        bt = lt[a]
                        be = le[a]
                    for k in range(nlev):
                        pk = pw[sp, k]
                        if pk == INF:
                            continue
                        v = levels[k]
                        t2 = bt + length / v
                        e2 = be + pk * length / v / 3600.0
                        m2 = bm
                        if t2 > dl[node]:
                            m2 += 1
                        if sv[node] > 0:
                            e2 = e2 + hov[sp] * sv[node] / 3600.0
                        t2 = t2 + sv[node]
                        if e2 + lbhome > budget + E_TOL:
                            continue
                        # misses that no completion can avoid
                        mlb = m2
                        for q in range(n):
                            if not (s >> q) & 1 and t2 + dist[node, q + 1] / vtop > dl[q + 1]:
                                mlb += 1
                        if mlb > best_m:
                            continue
                        if mlb == best_m and best_s == 0 and e2 + lbhome >= best_e - 1e-12:
                            continue
                        cm[nc] = m2
                        ct[nc] = t2
                        ce[nc] = e2
                        cp[nc] = a
                        ck[nc] = k
                        nc += 1
            created += nc
            if nc == 0:
                continue
            keep = pareto_keep(cm, ct, ce, nc, n)
            nk = keep.size
            if used + nk > cap:
                newcap = cap
                while used + nk > newcap:
                    newcap *= 2
                if newcap > max_labels:
                    status = 3
                    break
                lm2 = np.zeros(newcap, dtype=np.int64)
                lt2 = np.zeros(newcap)
                le2 = np.zeros(newcap)
                lp2 = np.full(newcap, -1, dtype=np.int64)
                lk2 = np.zeros(newcap, dtype=np.int64)
                ln2 = np.zeros(newcap, dtype=np.int64)
                lm2[:used] = lm[:used]
                lt2[:used] = lt[:used]
                le2[:used] = le[:used]
                lp2[:used] = lpar[:used]
                lk2[:used] = llv[:used]
                ln2[:used] = lnode[:used]
                lm, lt, le, lpar, llv, lnode = lm2, lt2, le2, lp2, lk2, ln2
                cap = newcap
            start[s * n + j] = used
            cnt[s * n + j] = nk
            e_home = ret_p[s] * dist[node, 0] / ret_v[s] / 3600.0
            for x in keep:
                lm[used] = cm[x]
                lt[used] = ct[x]
                le[used] = ce[x]
                lpar[used] = cp[x]
                llv[used] = ck[x]
                lnode[used] = j
                e_tot = ce[x] + e_home
                if e_tot <= budget + E_TOL and better(
                    cm[x] + skipped, skipped, e_tot, best_m, best_s, best_e
                ):
                    best_m = cm[x] + skipped
                    best_s = skipped
                    best_e = e_tot
                    best_label = used
                used += 1
        if status == 3:
            break
    order = np.zeros(n, dtype=np.int64)
    lvls = np.zeros(n + 1, dtype=np.int64)
    nv = 0
    if best_label >= 0:
        a = best_label
        while a >= 0:
            nv += 1
            a = lpar[a]
        a = best_label
        sfin = 0
        for d in range(nv - 1, -1, -1):
            order[d] = lnode[a]
            lvls[d] = llv[a]
            sfin |= 1 << lnode[a]
            a = lpar[a]
        kr = power_row(kind, p, mass[sfin], levels, mtom, row, False)
        lvls[nv] = kr
    elif best_label == -1:
        kr = power_row(kind, p, m0, levels, mtom, row, False)
        lvls[0] = kr if kr >= 0 else 0
    if status == 0 and best_label == -2:
        status = 1
    return status, order, nv, lvls, best_m, best_s, best_e, used, created
