"""Simulated annealing over order, skips and per-leg speed levels."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import (
    TERMS,
)
from uavplan.solvers._kernels.common import (
    CHECK_EVERY,
    INF,
    better,
    now,
    out_of_time,
)
from uavplan.solvers._kernels.tour import tour_eval
from uavplan.tolerances import ENERGY_TOL_WH

SKIP_WEIGHT = 0.5
"""Cost of a skipped waypoint, in misses (a skip costs less than a miss)."""
LATENESS_WEIGHT = 0.3
"""Cost of one unit of lateness (a stop late by the mean deadline or more), in misses."""
ENERGY_WEIGHT = 1.0
"""Cost of a whole budget of energy, in misses."""
OVER_BUDGET_PENALTY = 10.0
"""Cost of going over budget (or of a leg too heavy to fly), in misses."""
OVER_BUDGET_WEIGHT = 10.0
"""Cost per budget of energy over the budget, in misses."""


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
    """The annealer's guiding cost (see :func:`anneal_kernel`): misses, plus
    :data:`SKIP_WEIGHT` per skipped waypoint, :data:`LATENESS_WEIGHT` per unit of lateness and
    :data:`ENERGY_WEIGHT` per budget of energy; a plan over budget (or with a leg it cannot
    fly) pays :data:`OVER_BUDGET_PENALTY` plus :data:`OVER_BUDGET_WEIGHT` per budget over."""
    c = miss + SKIP_WEIGHT * (n - nv) + LATENESS_WEIGHT * late + ENERGY_WEIGHT * e / budget
    if not ok or e > budget + ENERGY_TOL_WH:
        c += OVER_BUDGET_PENALTY + OVER_BUDGET_WEIGHT * max(e - budget, 0.0) / budget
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
