"""Iterated local search, part 3: the moves and their neighbourhood scans (see
:mod:`uavplan.solvers._kernels.ils`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.solvers._kernels.common import better, jit_inline
from uavplan.solvers._kernels.ils_judge import score
from uavplan.solvers._kernels.ils_tables import BIG, Prefix, Screen, cell_of, randint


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

Key = tuple[int, int, float, int]
"""The best candidate of a scan so far: (misses, skipped, energy Wh, visited count or -1)."""


@jit_inline
def take(
    key: Key,
    cm: int,
    ce: float,
    cand_visited: int,
    cand: NDArray[np.int64],
    out: NDArray[np.int64],
) -> Key:
    """``key`` replaced by the candidate ``cand`` (misses ``cm``, energy ``ce`` Wh,
    ``cand_visited`` visited), copied to ``out``, when it is strictly better."""
    bm, bs, be, _ = key
    skipped = cand.size - cand_visited
    if cm < BIG and better(cm, skipped, ce, bm, bs, be):
        out[:] = cand
        return cm, skipped, ce, cand_visited
    return key


@jit
def scan_skipped(
    sc: Screen,
    pre: Prefix,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    bm: int,
    be: float,
    exchange: bool,
    cand: NDArray[np.int64],
    out: NDArray[np.int64],
    state: NDArray[np.int64],
) -> tuple[int, int, int, float]:
    """Bring back a skipped waypoint: inserted at its best position, or (``exchange``) flown
    in the place of a visited one, which is skipped instead."""
    n = perm.size
    evals = 0
    key = (bm, n - nv, be, -1)
    if exchange and nv in (0, n):
        return evals, -1, bm, be
    off = randint(state, n - nv)
    for r in range(n - nv):
        j = nv + (r + off) % (n - nv)
        for b in range(nv if exchange else nv + 1):
            if exchange:
                mv_swap(perm, b, j, cand)
                cand_visited = nv
            else:
                cand_visited = mv_insert(perm, nv, j, b, cand)
            evals += 1
            cm, ce = score(sc, pre, cand, cand_visited, nlv, b, key[0])
            key = take(key, cm, ce, cand_visited, cand, out)
        if key[3] >= 0:
            break
    return evals, key[3], key[0], key[2]


@jit
def scan_remove(
    sc: Screen,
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
    key = (bm, perm.size - nv, be, -1)
    for a in range(nv):
        cand_visited = mv_remove(perm, nv, a, cand)
        cm, ce = score(sc, pre, cand, cand_visited, nlv, a, key[0])
        key = take(key, cm, ce, cand_visited, cand, out)
    return nv, key[3], key[0], key[2]


@jit
def scan_relocate(
    sc: Screen,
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
    key = (bm, n - nv, be, -1)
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
                cm, ce = score(sc, pre, cand, nv, nlv, lo, key[0])
                key = take(key, cm, ce, nv, cand, out)
        if key[3] >= 0:
            break
    return evals, key[3], key[0], key[2]


@jit
def scan_join(
    sc: Screen,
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
    key = (bm, n - nv, be, -1)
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
            cm, ce = score(sc, pre, cand, nv, nlv, a, key[0])
            key = take(key, cm, ce, nv, cand, out)
        if key[3] >= 0:
            break
    return evals, key[3], key[0], key[2]


@jit
def scan_speed(
    sc: Screen,
    pre: Prefix,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    bm: int,
    be: float,
) -> tuple[int, bool, int, float]:
    """Fly one leg at another level that the tables try at its mass (:attr:`Screen.nd`);
    the first change that helps is made in ``nlv``. Returns (evaluations, changed, misses,
    energy Wh)."""
    n = perm.size
    pmass = pre[3]
    evals = 0
    bs = n - nv
    for a in range(nv):
        node = perm[a] + 1
        c, _ = cell_of(pmass[a], sc.m_lo, sc.inv_step)
        k0 = nlv[node]
        for k in range(sc.topc[c] + 1):
            if k == k0 or not sc.nd[c, k]:
                continue
            nlv[node] = k
            evals += 1
            cm, ce = score(sc, pre, perm, nv, nlv, a, bm)
            if cm < BIG and better(cm, bs, ce, bm, bs, be):
                return evals, True, cm, ce
            nlv[node] = k0
    return evals, False, bm, be
