"""Compiled kernels of the iterated local search (numba, with a pure-Python fallback).

Same conventions as :mod:`uavplan.solvers._kernels` (node 0 the depot, node ``i + 1``
waypoint ``i``, levels indices into the increasing speed levels). A solution is a
permutation ``perm`` of the waypoints whose first ``nv`` entries are flown in that order
(the rest skipped) and a speed level per waypoint, ``nlv[node]``, for the leg into it; the
return leg flies at the level of least energy.

Inside the search a candidate is judged with power tables: energy per metre (Wh/m) per
level and hover energy per second (Wh/s) on a grid of :data:`GRID` carried masses between
the lightest and the heaviest mass any flight can have, linearly interpolated, and per grid
cell the fastest level allowed at both ends of the cell (so the tables never pick a level
the thrust limit forbids). Every plan kept as the best is re-judged with the exact power
formulas (:func:`exact_eval`, the evaluator's arithmetic) and its speeds re-optimised for
its order by :func:`uavplan.solvers._kernels.speeds_kernel`; the tables only steer.

Randomness is a Park-Miller stream seeded by ``seed``, and the search stops after a given
number of candidate evaluations, so the same seed gives the same plan on any machine,
compiled or not; a wall-clock limit only guards against a slow machine.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import HAVE_NUMBA, jit
from uavplan.carried_mass import TERMS, mass_add, mass_begin, mass_value
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels import INF, better, now, power_row, speeds_kernel, top_level
from uavplan.tolerances import ENERGY_TOL_WH

F = TypeVar("F", bound=Callable[..., Any])


def jit_inline(func: F) -> F:
    """:func:`uavplan._jit.jit`, and inlined into its callers by numba: the candidate
    judgement runs millions of times, and a call would pay for the reference counts of
    every array it is passed."""
    if not HAVE_NUMBA:
        return func
    import numba

    njit: Callable[..., Any] = numba.njit
    compiled: F = njit(cache=True, inline="always")(func)
    return compiled


GRID = 513
"""Masses (grid points) in the power tables."""
NEAR = 16
"""Nearest neighbours per waypoint that the order moves join it to (granular moves)."""
RESTART_AFTER = 40
"""Kicks without a new best after which the walk restarts from the best."""
BIG = 1 << 30

Tables = tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.int64],
    float,
    float,
    float,
]
"""What :func:`table_eval` judges with: dist, pay, dl, sv, 1 / levels (s/m); energy per
metre (Wh/m, grid x level), hover energy per second (Wh/s), fastest and least-energy level
per cell; budget (Wh), lightest mass (kg), grid points per kg."""
Prefix = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]
"""Time (s), energy (Wh), misses and mass (kg) before each leg of the current solution."""


# ---------------------------------------------------------------------------------------
# Random numbers.


@jit
def rand01(state: NDArray[np.int64]) -> float:
    """Park-Miller minimal standard generator: uniform in (0, 1); same stream everywhere."""
    state[0] = (state[0] * 48271) % 2147483647
    return float(state[0] / 2147483647.0)


@jit
def randint(state: NDArray[np.int64], n: int) -> int:
    """Uniform integer in [0, n) (0 when n <= 0)."""
    if n <= 0:
        return 0
    r = int(rand01(state) * n)
    return r if r < n else n - 1


# ---------------------------------------------------------------------------------------
# Power tables over the carried mass.


@jit
def mass_tables(
    kind: int,
    p: NDArray[np.float64],
    levels: NDArray[np.float64],
    mtom: float,
    m_lo: float,
    m_hi: float,
) -> tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.bool_],
]:
    """Tables on ``GRID`` masses from ``m_lo`` to ``m_hi`` (kg): energy per metre per level
    (Wh/m, inf where not allowed), hover energy per second (Wh/s); per cell between grid
    points ``g`` and ``g + 1``: the fastest level allowed at both ends (-1 if none), the
    level of least energy per metre allowed at both ends, and which levels are not dominated
    (no faster level costs no more per metre) at the cell's lower end."""
    nlev = levels.size
    epm = np.empty((GRID, nlev))
    hov = np.empty(GRID)
    top = np.empty(GRID, dtype=np.int64)
    row = np.empty(nlev)
    step = (m_hi - m_lo) / (GRID - 1)
    for g in range(GRID):
        m = m_lo + g * step
        top[g] = top_level(kind, p, m, levels, mtom)
        for k in range(nlev):
            if k <= top[g]:
                epm[g, k] = power_at(kind, p, m, levels[k]) / levels[k] / 3600.0
            else:
                epm[g, k] = INF
        hov[g] = power_at(kind, p, m, 0.0) / 3600.0
    topc = np.empty(GRID - 1, dtype=np.int64)
    retc = np.empty(GRID - 1, dtype=np.int64)
    nd = np.zeros((GRID - 1, nlev), dtype=np.bool_)
    for c in range(GRID - 1):
        tk = min(top[c], top[c + 1])
        topc[c] = tk
        best = -1
        best_e = INF
        for k in range(tk + 1):
            e = epm[c, k] + epm[c + 1, k]
            if e < best_e:
                best_e = e
                best = k
        retc[c] = best
        power_row(kind, p, m_lo + c * step, levels, mtom, row, True)
        for k in range(tk + 1):
            nd[c, k] = row[k] != INF
    return epm, hov, topc, retc, nd


@jit_inline
def cell_of(mass: float, m_lo: float, inv_step: float) -> tuple[int, float]:
    """Grid cell of ``mass`` (kg) and the fraction of the way through it."""
    u = (mass - m_lo) * inv_step
    if u <= 0.0:
        return 0, 0.0
    c = int(u)
    if c >= GRID - 1:
        return GRID - 2, 1.0
    return c, u - c


# ---------------------------------------------------------------------------------------
# Judging tours.


@jit_inline
def table_eval(
    tb: Tables,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    lo: int,
    t: float,
    e: float,
    miss: int,
    mass: float,
    miss_cap: int,
) -> tuple[int, float]:
    """Fly ``perm[lo:nv]`` and home from the state before leg ``lo`` (time s, energy Wh,
    misses, mass kg) with the tables ``tb``. Returns (misses among visited, energy Wh), or
    (BIG, inf) as soon as the misses pass ``miss_cap``, the energy the budget, or a leg is
    not flyable."""
    dist, pay, dl, sv, inv_v, epm, hov, topc, retc, budget, m_lo, inv_step = tb
    prev = 0 if lo == 0 else perm[lo - 1] + 1
    for pos in range(lo, nv):
        node = perm[pos] + 1
        c, f = cell_of(mass, m_lo, inv_step)
        tk = topc[c]
        if tk < 0:
            return BIG, INF
        k = min(nlv[node], tk)
        length = dist[prev, node]
        t = t + length * inv_v[k]
        e = e + (epm[c, k] + f * (epm[c + 1, k] - epm[c, k])) * length
        if t > dl[node]:
            miss += 1
            if miss > miss_cap:
                return BIG, INF
        s = sv[node]
        if s > 0:
            e = e + (hov[c] + f * (hov[c + 1] - hov[c])) * s
            t = t + s
        if e > budget:
            return BIG, INF
        mass = mass - pay[node]
        prev = node
    c, f = cell_of(mass, m_lo, inv_step)
    k = retc[c]
    if k < 0:
        return BIG, INF
    e = e + (epm[c, k] + f * (epm[c + 1, k] - epm[c, k])) * dist[prev, 0]
    if e > budget:
        return BIG, INF
    return miss, e


@jit
def table_prefix(
    tb: Tables,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    m0: float,
    pre: Prefix,
) -> None:
    """Record into ``pre`` (time s, energy Wh, misses, mass kg) the state before each leg
    of ``perm[:nv]`` and after the last stop, as :func:`table_eval` computes it."""
    dist, pay, dl, sv, inv_v, epm, hov, topc, _, _, m_lo, inv_step = tb
    pt, pe, pm, pmass = pre
    t = 0.0
    e = 0.0
    miss = 0
    mass = m0
    prev = 0
    for pos in range(nv):
        pt[pos] = t
        pe[pos] = e
        pm[pos] = miss
        pmass[pos] = mass
        node = perm[pos] + 1
        c, f = cell_of(mass, m_lo, inv_step)
        k = min(nlv[node], max(topc[c], 0))
        length = dist[prev, node]
        t = t + length * inv_v[k]
        e = e + (epm[c, k] + f * (epm[c + 1, k] - epm[c, k])) * length
        if t > dl[node]:
            miss += 1
        s = sv[node]
        if s > 0:
            e = e + (hov[c] + f * (hov[c + 1] - hov[c])) * s
            t = t + s
        mass = mass - pay[node]
        prev = node
    pt[nv] = t
    pe[nv] = e
    pm[nv] = miss
    pmass[nv] = mass


@jit_inline
def score(
    tb: Tables,
    pre: Prefix,
    cand: NDArray[np.int64],
    cnv: int,
    nlv: NDArray[np.int64],
    lo: int,
    cap: int,
) -> tuple[int, float]:
    """Total misses (skipped ones included) and energy (Wh) of the candidate ``cand[:cnv]``,
    which flies the current solution's first ``lo`` legs; (BIG, inf) when it misses more
    than ``cap`` or breaks the budget."""
    n = cand.size
    pt, pe, pm, pmass = pre
    m, e = table_eval(tb, cand, cnv, nlv, lo, pt[lo], pe[lo], pm[lo], pmass[lo], cap - (n - cnv))
    if m >= BIG:
        return BIG, INF
    return m + n - cnv, e


@jit
def full_score(
    tb: Tables, perm: NDArray[np.int64], nv: int, nlv: NDArray[np.int64], m0: float
) -> tuple[int, float]:
    """Total misses and energy (Wh) of ``perm[:nv]`` with the tables; (BIG, inf) when it
    breaks the budget or a leg is not flyable."""
    n = perm.size
    m, e = table_eval(tb, perm, nv, nlv, 0, 0.0, 0.0, 0, m0, BIG)
    if m >= BIG:
        return BIG, INF
    return m + n - nv, e


@jit
def exact_eval(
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
    nlv: NDArray[np.int64],
    used: NDArray[np.int64],
) -> tuple[int, float, bool]:
    """Fly ``perm[:nv]`` at the levels ``nlv`` (each clipped to the fastest the leg's mass
    allows) and home at the level of least energy, with the exact power formulas in the
    evaluator's order of operations; the levels flown go to ``used``. Returns (misses
    among visited, energy Wh, every leg flyable)."""
    row = np.empty(levels.size)
    acc = np.zeros(TERMS)
    n_terms = mass_begin(acc, m0)
    mass = mass_value(acc, n_terms)
    t = 0.0
    e = 0.0
    miss = 0
    prev = 0
    ok = True
    for pos in range(nv + 1):
        node = perm[pos] + 1 if pos < nv else 0
        if node != 0:
            top = top_level(kind, p, mass, levels, mtom)
            if top < 0:
                ok = False
                top = 0
            k = nlv[node] if nlv[node] <= top else top
        else:
            k = power_row(kind, p, mass, levels, mtom, row, False)
            if k < 0:
                ok = False
                k = 0
        used[pos] = k
        v = levels[k]
        length = dist[prev, node]
        pw = power_at(kind, p, mass, v)
        t = t + length / v
        e = e + pw * length / v / 3600.0
        if node != 0:
            if t > dl[node]:
                miss += 1
            if sv[node] > 0:
                e = e + power_at(kind, p, mass, 0.0) * sv[node] / 3600.0
            t = t + sv[node]
            n_terms = mass_add(acc, n_terms, -pay[node])
            mass = mass_value(acc, n_terms)
        prev = node
    return miss, e, ok


# ---------------------------------------------------------------------------------------
# Moves: each writes the candidate into ``out`` and returns (visited count, first leg that
# changed).


@jit_inline
def mv_insert(perm: NDArray[np.int64], nv: int, j: int, b: int, out: NDArray[np.int64]) -> int:
    """Skipped ``perm[j]`` (j >= nv) flown at position ``b`` (0..nv)."""
    x = perm[j]
    for q in range(b):
        out[q] = perm[q]
    out[b] = x
    for q in range(b, nv):
        out[q + 1] = perm[q]
    w = nv + 1
    for q in range(nv, perm.size):
        if q != j:
            out[w] = perm[q]
            w += 1
    return nv + 1


@jit_inline
def mv_remove(perm: NDArray[np.int64], nv: int, a: int, out: NDArray[np.int64]) -> int:
    """Visited ``perm[a]`` skipped."""
    for q in range(a):
        out[q] = perm[q]
    for q in range(a + 1, nv):
        out[q - 1] = perm[q]
    out[nv - 1] = perm[a]
    for q in range(nv, perm.size):
        out[q] = perm[q]
    return nv - 1


@jit_inline
def mv_relocate(
    perm: NDArray[np.int64], nv: int, a: int, seg: int, b: int, out: NDArray[np.int64]
) -> int:
    """Segment ``perm[a:a + seg]`` moved to fly just before the waypoint now at position
    ``b`` (``b = nv``: at the end); ``b`` outside ``[a, a + seg]``. Returns the first
    changed position."""
    out[:] = perm
    if b < a:
        for q in range(seg):
            out[b + q] = perm[a + q]
        for q in range(b, a):
            out[q + seg] = perm[q]
        return b
    # b > a + seg: the waypoints a + seg .. b - 1 move forward by seg
    w = a
    for q in range(a + seg, b):
        out[w] = perm[q]
        w += 1
    for q in range(seg):
        out[w + q] = perm[a + q]
    return a


@jit_inline
def mv_reverse(perm: NDArray[np.int64], a: int, b: int, out: NDArray[np.int64]) -> None:
    """Positions ``a..b`` flown in reverse (2-opt)."""
    out[:] = perm
    for q in range(b - a + 1):
        out[a + q] = perm[b - q]


@jit_inline
def mv_swap(perm: NDArray[np.int64], a: int, b: int, out: NDArray[np.int64]) -> None:
    """Entries ``a`` and ``b`` exchanged (two visited, or a visited and a skipped one)."""
    out[:] = perm
    out[a] = perm[b]
    out[b] = perm[a]


# ---------------------------------------------------------------------------------------
# Neighbourhoods. Each scans its moves from a random starting point, keeps the best
# candidate that beats the key (bm misses, bs skipped, be Wh) for the first waypoint (or
# segment) that has one, writes it to ``out`` and returns (evaluations, its visited count or
# -1 if none, misses, energy Wh).


@jit
def scan_insert(
    tb: Tables,
    pre: Prefix,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    bm: int,
    be: float,
    cand: NDArray[np.int64],
    out: NDArray[np.int64],
    state: NDArray[np.int64],
) -> tuple[int, int, int, float]:
    """Insert a skipped waypoint at its best position."""
    n = perm.size
    evals = 0
    bs = n - nv
    got = -1
    off = randint(state, n - nv)
    for r in range(n - nv):
        j = nv + (r + off) % (n - nv)
        for b in range(nv + 1):
            cnv = mv_insert(perm, nv, j, b, cand)
            evals += 1
            cm, ce = score(tb, pre, cand, cnv, nlv, b, bm)
            if cm < BIG and better(cm, n - cnv, ce, bm, bs, be):
                bm, bs, be, got = cm, n - cnv, ce, cnv
                out[:] = cand
        if got >= 0:
            break
    return evals, got, bm, be


@jit
def scan_remove(
    tb: Tables,
    pre: Prefix,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    bm: int,
    be: float,
    cand: NDArray[np.int64],
    out: NDArray[np.int64],
) -> tuple[int, int, int, float]:
    """Skip the visited waypoint whose removal helps most (only ever when it saves a miss)."""
    n = perm.size
    evals = 0
    bs = n - nv
    got = -1
    for a in range(nv):
        cnv = mv_remove(perm, nv, a, cand)
        evals += 1
        cm, ce = score(tb, pre, cand, cnv, nlv, a, bm)
        if cm < BIG and better(cm, n - cnv, ce, bm, bs, be):
            bm, bs, be, got = cm, n - cnv, ce, cnv
            out[:] = cand
    return evals, got, bm, be


@jit
def scan_relocate(
    tb: Tables,
    pre: Prefix,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    bm: int,
    be: float,
    seg_lo: int,
    seg_hi: int,
    near: NDArray[np.int64],
    posof: NDArray[np.int64],
    cand: NDArray[np.int64],
    out: NDArray[np.int64],
    state: NDArray[np.int64],
) -> tuple[int, int, int, float]:
    """Move a segment of ``seg_lo``-``seg_hi`` waypoints just before or after one of its
    first waypoint's near neighbours, or to the start or the end (or-opt)."""
    n = perm.size
    kn = near.shape[1] if n > 1 else 0
    evals = 0
    bs = n - nv
    got = -1
    off = randint(state, nv)
    for r in range(nv):
        a = (r + off) % nv
        for seg in range(seg_lo, seg_hi + 1):
            if a + seg > nv:
                break
            x = perm[a]
            for qq in range(2 * kn + 2):
                if qq < 2 * kn:
                    w = near[x + 1, qq >> 1]
                    if posof[w] >= nv:
                        continue
                    b = posof[w] + 1 - (qq & 1)  # just after w, or just before it
                elif qq == 2 * kn:
                    b = 0
                else:
                    b = nv
                if a <= b <= a + seg:
                    continue
                lo = mv_relocate(perm, nv, a, seg, b, cand)
                evals += 1
                cm, ce = score(tb, pre, cand, nv, nlv, lo, bm)
                if cm < BIG and better(cm, bs, ce, bm, bs, be):
                    bm, be, got = cm, ce, nv
                    out[:] = cand
        if got >= 0:
            break
    return evals, got, bm, be


@jit
def scan_exchange(
    tb: Tables,
    pre: Prefix,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    bm: int,
    be: float,
    cand: NDArray[np.int64],
    out: NDArray[np.int64],
    state: NDArray[np.int64],
) -> tuple[int, int, int, float]:
    """Fly a skipped waypoint in the place of a visited one, which is skipped instead."""
    n = perm.size
    evals = 0
    bs = n - nv
    got = -1
    if nv in (0, n):
        return evals, got, bm, be
    off = randint(state, n - nv)
    for r in range(n - nv):
        j = nv + (r + off) % (n - nv)
        for a in range(nv):
            mv_swap(perm, a, j, cand)
            evals += 1
            cm, ce = score(tb, pre, cand, nv, nlv, a, bm)
            if cm < BIG and better(cm, bs, ce, bm, bs, be):
                bm, be, got = cm, ce, nv
                out[:] = cand
        if got >= 0:
            break
    return evals, got, bm, be


@jit
def scan_join(
    tb: Tables,
    pre: Prefix,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    bm: int,
    be: float,
    reverse: bool,
    near: NDArray[np.int64],
    posof: NDArray[np.int64],
    cand: NDArray[np.int64],
    out: NDArray[np.int64],
    state: NDArray[np.int64],
) -> tuple[int, int, int, float]:
    """Fly a near neighbour of the stop before position ``a`` next: by reversing the order
    from ``a`` to it (2-opt, ``reverse``) or by swapping the two."""
    n = perm.size
    kn = near.shape[1] if n > 1 else 0
    evals = 0
    bs = n - nv
    got = -1
    off = randint(state, nv)
    for r in range(nv):
        a = (r + off) % nv
        prev = 0 if a == 0 else perm[a - 1] + 1
        for qq in range(kn):
            b = posof[near[prev, qq]]
            if b >= nv or b <= a:
                continue
            if reverse:
                mv_reverse(perm, a, b, cand)
            else:
                mv_swap(perm, a, b, cand)
            evals += 1
            cm, ce = score(tb, pre, cand, nv, nlv, a, bm)
            if cm < BIG and better(cm, bs, ce, bm, bs, be):
                bm, be, got = cm, ce, nv
                out[:] = cand
        if got >= 0:
            break
    return evals, got, bm, be


@jit
def scan_speed(
    tb: Tables,
    pre: Prefix,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    bm: int,
    be: float,
    nd: NDArray[np.bool_],
) -> tuple[int, bool, int, float]:
    """Fly one leg at another level that is not dominated at its mass; the first change
    that helps is made in ``nlv``. Returns (evaluations, changed, misses, energy Wh)."""
    n = perm.size
    topc = tb[7]
    m_lo = tb[10]
    inv_step = tb[11]
    pmass = pre[3]
    evals = 0
    bs = n - nv
    for a in range(nv):
        node = perm[a] + 1
        c, _ = cell_of(pmass[a], m_lo, inv_step)
        k0 = nlv[node]
        for k in range(topc[c] + 1):
            if k == k0 or not nd[c, k]:
                continue
            nlv[node] = k
            evals += 1
            cm, ce = score(tb, pre, perm, nv, nlv, a, bm)
            if cm < BIG and better(cm, bs, ce, bm, bs, be):
                return evals, True, cm, ce
            nlv[node] = k0
    return evals, False, bm, be


# ---------------------------------------------------------------------------------------
# The search.


@jit
def nearest(dist: NDArray[np.float64], k: int) -> NDArray[np.int64]:
    """The ``k`` nearest waypoints (indices) of every node, the depot's (row 0) too."""
    n = dist.shape[0] - 1
    near = np.zeros((n + 1, max(k, 1)), dtype=np.int64)
    for i in range(n + 1):
        d = dist[i, 1:].copy()
        if i > 0:
            d[i - 1] = INF
        idx = np.argsort(d, kind="mergesort")
        for q in range(k):
            near[i, q] = idx[q]
    return near


@jit
def ils_kernel(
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
    evaluations: int,
    seed: int,
    time_limit: float,
) -> tuple[NDArray[np.int64], int, NDArray[np.int64], int, int, float, int, int, int, bool]:
    """Iterated local search from ``perm0[:nv0]`` flown at ``lvl0`` (per leg).

    Descent: the neighbourhoods in the order relocate one waypoint, exchange a visited and
    a skipped one, 2-opt, relocate two or three, swap, insert a skipped one, then remove one
    or change a leg's level; the first that improves (misses, skipped, energy) is taken and
    the descent starts over, until none does. The order moves come first so that after a
    kick the order is repaired before the skipped waypoints come back. Kick: 1 to
    max(2, nv / 8) random visited waypoints skipped and a random segment reversed; the walk
    goes on from the new local optimum when it misses no more than the walk's, and restarts
    from the best after :data:`RESTART_AFTER` kicks without a new best. Every local optimum
    that may beat the best gets its exact best speeds and the exact judgement. Stops after
    ``evaluations`` candidate evaluations (or ``time_limit`` s, when > 0).

    Returns (best perm, visited count, levels per leg, misses, skipped, energy Wh,
    evaluations made, kicks, new bests, stopped by the time limit).
    """
    n = dist.shape[0] - 1
    nlev = levels.size
    state = np.zeros(1, dtype=np.int64)
    state[0] = (seed % 2147483646) + 1
    # the lightest and heaviest carried mass any flight can have
    m_lo = m0
    m_hi = m0
    for j in range(1, n + 1):
        if pay[j] > 0:
            m_lo -= pay[j]
        else:
            m_hi -= pay[j]
    m_hi = max(m_hi, m_lo + 1e-6)
    epm, hov, topc, retc, nd = mass_tables(kind, p, levels, mtom, m_lo, m_hi)
    inv_step = (GRID - 1) / (m_hi - m_lo)
    tb = (dist, pay, dl, sv, 1.0 / levels, epm, hov, topc, retc, budget, m_lo, inv_step)
    near = nearest(dist, min(NEAR, n - 1) if n > 1 else 0)
    pre = (np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1, dtype=np.int64), np.zeros(n + 1))
    posof = np.zeros(n, dtype=np.int64)
    cand = perm0.copy()
    out = perm0.copy()
    used = np.zeros(n + 1, dtype=np.int64)
    # the solution being improved
    perm = perm0.copy()
    nv = nv0
    nlv = np.full(n + 1, nlev - 1, dtype=np.int64)
    for pos in range(nv0):
        nlv[perm0[pos] + 1] = lvl0[pos]
    cur_m, cur_e = full_score(tb, perm, nv, nlv, m0)
    # the best, judged exactly
    best_perm = perm.copy()
    best_nlv = nlv.copy()
    best_nv = nv
    best_lvl = np.zeros(n + 1, dtype=np.int64)
    best_m, best_s, best_e = n + 1, n + 1, INF
    m_ex, e_ex, ok_ex = exact_eval(
        kind, p, dist, pay, dl, sv, levels, mtom, m0, perm, nv, nlv, best_lvl
    )
    if ok_ex and e_ex <= budget + ENERGY_TOL_WH:
        best_m, best_s, best_e = m_ex + n - nv, n - nv, e_ex
    # the walk
    walk_perm = perm.copy()
    walk_nlv = nlv.copy()
    walk_nv = nv
    walk_m = cur_m
    evals = 0
    kicks = 0
    bests = 0
    stale = 0
    stopped = False
    clock = now()
    while True:
        # ---- descent
        improved = True
        while improved and not stopped:
            improved = False
            table_prefix(tb, perm, nv, nlv, m0, pre)
            for q in range(n):
                posof[perm[q]] = q
            for step in range(7):
                if evals >= evaluations or (time_limit > 0 and now() - clock > time_limit):
                    stopped = evals < evaluations
                    break
                got = -1
                if step == 0:
                    ev, got, cm, ce = scan_relocate(
                        tb, pre, perm, nv, nlv, cur_m, cur_e, 1, 1, near, posof, cand, out, state
                    )
                elif step == 1:
                    ev, got, cm, ce = scan_exchange(
                        tb, pre, perm, nv, nlv, cur_m, cur_e, cand, out, state
                    )
                elif step in (2, 4):
                    ev, got, cm, ce = scan_join(
                        tb,
                        pre,
                        perm,
                        nv,
                        nlv,
                        cur_m,
                        cur_e,
                        step == 2,
                        near,
                        posof,
                        cand,
                        out,
                        state,
                    )
                elif step == 3:
                    ev, got, cm, ce = scan_relocate(
                        tb, pre, perm, nv, nlv, cur_m, cur_e, 2, 3, near, posof, cand, out, state
                    )
                elif step == 5:
                    ev, got, cm, ce = scan_insert(
                        tb, pre, perm, nv, nlv, cur_m, cur_e, cand, out, state
                    )
                else:
                    ev, got, cm, ce = scan_remove(tb, pre, perm, nv, nlv, cur_m, cur_e, cand, out)
                    if got < 0:
                        ev2, changed, cm, ce = scan_speed(tb, pre, perm, nv, nlv, cur_m, cur_e, nd)
                        ev += ev2
                        if changed:
                            got = nv
                            out[:] = perm
                evals += ev
                if got >= 0:
                    perm[:] = out
                    nv = got
                    cur_m, cur_e = cm, ce
                    improved = True
                    break
        # ---- a local optimum: may it beat the best? Judge it exactly, with its best speeds
        if better(cur_m, n - nv, cur_e, best_m, best_s, best_e + 1e-9 * best_e):
            remaining = time_limit - (now() - clock) if time_limit > 0 else 0.0
            found, _, _, slv, _, _ = speeds_kernel(
                kind,
                p,
                dist,
                pay,
                dl,
                sv,
                levels,
                mtom,
                m0,
                budget,
                perm,
                nv,
                max(remaining, 1e-6) if time_limit > 0 else 0.0,
            )
            if found:
                for pos in range(nv):
                    nlv[perm[pos] + 1] = slv[pos]
            m_ex, e_ex, ok_ex = exact_eval(
                kind, p, dist, pay, dl, sv, levels, mtom, m0, perm, nv, nlv, used
            )
            if (
                ok_ex
                and e_ex <= budget + ENERGY_TOL_WH
                and better(m_ex + n - nv, n - nv, e_ex, best_m, best_s, best_e)
            ):
                best_m, best_s, best_e = m_ex + n - nv, n - nv, e_ex
                best_perm[:] = perm
                best_nlv[:] = nlv
                best_nv = nv
                best_lvl[:] = used
                bests += 1
                stale = 0
            cur_m, cur_e = full_score(tb, perm, nv, nlv, m0)
        if stopped or evals >= evaluations:
            break
        if time_limit > 0 and now() - clock > time_limit:
            stopped = True
            break
        # ---- acceptance, and a restart from the best when the walk goes stale
        stale += 1
        if cur_m <= walk_m:
            walk_perm[:] = perm
            walk_nlv[:] = nlv
            walk_nv = nv
            walk_m = cur_m
        if stale >= RESTART_AFTER:
            stale = 0
            walk_perm[:] = best_perm
            walk_nlv[:] = best_nlv
            walk_nv = best_nv
            walk_m, _ = full_score(tb, walk_perm, walk_nv, walk_nlv, m0)
        # ---- kick: skip a few visited waypoints, reverse a random segment
        kicks += 1
        perm[:] = walk_perm
        nlv[:] = walk_nlv
        nv = walk_nv
        drop = 1 + randint(state, max(2, nv // 8))
        for _ in range(drop):
            if nv == 0:
                break
            mv_remove(perm, nv, randint(state, nv), cand)
            perm[:] = cand
            nv -= 1
        if nv >= 3:
            a = randint(state, nv)
            b = randint(state, nv)
            if a > b:
                a, b = b, a
            if b > a:
                mv_reverse(perm, a, b, cand)
                perm[:] = cand
        cur_m, cur_e = full_score(tb, perm, nv, nlv, m0)
        evals += 1
    return best_perm, best_nv, best_lvl, best_m, best_s, best_e, evals, kicks, bests, stopped
