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
    KernelProblem,
    better,
    jit_inline,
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
def _cost(miss: int, late: float, e: float, ok: bool, n: int, nv: int, budget_wh: float) -> float:
    """The annealer's guiding cost (see :func:`anneal_kernel`): misses, plus
    :data:`SKIP_WEIGHT` per skipped waypoint, :data:`LATENESS_WEIGHT` per unit of lateness and
    :data:`ENERGY_WEIGHT` per budget of energy; a plan over budget (or with a leg it cannot
    fly) pays :data:`OVER_BUDGET_PENALTY` plus :data:`OVER_BUDGET_WEIGHT` per budget over."""
    c = miss + SKIP_WEIGHT * (n - nv) + LATENESS_WEIGHT * late + ENERGY_WEIGHT * e / budget_wh
    if not ok or e > budget_wh + ENERGY_TOL_WH:
        c += OVER_BUDGET_PENALTY + OVER_BUDGET_WEIGHT * max(e - budget_wh, 0.0) / budget_wh
    return c


@jit
def mean_deadline(problem: KernelProblem) -> float:
    """Mean deadline (s) of the waypoints, at least 1 s: the unit of lateness."""
    dist_m = problem.dist_m
    deadline_s = problem.deadline_s
    n = dist_m.shape[0] - 1
    mean_deadline_s = 0.0
    for j in range(1, n + 1):
        mean_deadline_s += deadline_s[j]
    return max(mean_deadline_s / n, 1.0)


# ---------------------------------------------------------------------------------------
# The moves. Each changes the candidate (``perm``: the order, its first ``nv`` entries
# visited; ``lvl``: the level per leg) in place, drawing from the random stream ``state``.


@jit_inline
def swap_move(perm: NDArray[np.int64], nv: int, state: NDArray[np.int64]) -> None:
    """Swap two visited waypoints."""
    a = _randint(state, nv)
    b = _randint(state, nv)
    perm[a], perm[b] = perm[b], perm[a]


@jit_inline
def insert_move(perm: NDArray[np.int64], nv: int, state: NDArray[np.int64]) -> None:
    """Move one visited waypoint to another place among the visited."""
    a = _randint(state, nv)
    b = _randint(state, nv)
    x = perm[a]
    if a < b:
        for q in range(a, b):
            perm[q] = perm[q + 1]
    else:
        for q in range(a, b, -1):
            perm[q] = perm[q - 1]
    perm[b] = x


@jit_inline
def reverse_move(perm: NDArray[np.int64], nv: int, state: NDArray[np.int64]) -> None:
    """2-opt: reverse a segment of the visited waypoints."""
    a = _randint(state, nv)
    b = _randint(state, nv)
    if a > b:
        a, b = b, a
    while a < b:
        perm[a], perm[b] = perm[b], perm[a]
        a += 1
        b -= 1


@jit_inline
def skip_move(
    perm: NDArray[np.int64], lvl: NDArray[np.int64], nv: int, state: NDArray[np.int64]
) -> int:
    """Move a visited waypoint to the skipped part; returns the new visited count."""
    a = _randint(state, nv)
    x = perm[a]
    for q in range(a, nv - 1):
        perm[q] = perm[q + 1]
    perm[nv - 1] = x
    for q in range(a, nv):
        lvl[q] = lvl[q + 1]
    return nv - 1


@jit_inline
def unskip_move(
    problem: KernelProblem,
    perm: NDArray[np.int64],
    lvl: NDArray[np.int64],
    nv: int,
    state: NDArray[np.int64],
    trial_perm: NDArray[np.int64],
    trial_lvl: NDArray[np.int64],
    used: NDArray[np.int64],
    mean_deadline_s: float,
    acc: NDArray[np.float64],
) -> int:
    """Insert a skipped waypoint at the best (by :func:`_cost`) of up to 6 places, flown at
    the top level; ``trial_perm``, ``trial_lvl``, ``used`` and ``acc`` are scratch. Returns
    the new visited count."""
    dist_m = problem.dist_m
    levels_ms = problem.levels_ms
    budget_wh = problem.budget_wh
    n = dist_m.shape[0] - 1
    nlev = levels_ms.size
    a = nv + _randint(state, n - nv)
    x = perm[a]
    perm[a] = perm[nv]
    perm[nv] = x
    lvl[nv + 1] = lvl[nv]
    lvl[nv] = nlev - 1
    nv += 1
    ntry = min(nv, 6)
    best_b = nv - 1
    best_c = INF
    for tr in range(ntry):
        b = tr if nv <= 6 else _randint(state, nv)
        trial_perm[:] = perm
        trial_lvl[:] = lvl
        for q in range(nv - 1, b, -1):
            trial_perm[q] = trial_perm[q - 1]
            trial_lvl[q] = trial_lvl[q - 1]
        trial_perm[b] = x
        trial_lvl[b] = nlev - 1
        tm, tl, te, tok = tour_eval(problem, trial_perm, nv, trial_lvl, used, mean_deadline_s, acc)
        tc = _cost(tm, tl, te, tok, n, nv, budget_wh)
        if tc < best_c:
            best_c = tc
            best_b = b
    for q in range(nv - 1, best_b, -1):
        perm[q] = perm[q - 1]
        lvl[q] = lvl[q - 1]
    perm[best_b] = x
    lvl[best_b] = nlev - 1
    return nv


@jit_inline
def exchange_move(perm: NDArray[np.int64], nv: int, n: int, state: NDArray[np.int64]) -> None:
    """Exchange a visited and a skipped waypoint."""
    a = _randint(state, nv)
    b = nv + _randint(state, n - nv)
    perm[a], perm[b] = perm[b], perm[a]


@jit_inline
def level_move(lvl: NDArray[np.int64], nv: int, nlev: int, state: NDArray[np.int64]) -> None:
    """Change the speed level of one leg: to any level, or one up, or one down."""
    a = _randint(state, nv + 1)
    if _rand(state) < 0.5:
        lvl[a] = _randint(state, nlev)
    elif _rand(state) < 0.5:
        lvl[a] = min(lvl[a] + 1, nlev - 1)
    else:
        lvl[a] = max(lvl[a] - 1, 0)


@jit_inline
def propose(
    problem: KernelProblem,
    perm: NDArray[np.int64],
    lvl: NDArray[np.int64],
    nv: int,
    state: NDArray[np.int64],
    trial_perm: NDArray[np.int64],
    trial_lvl: NDArray[np.int64],
    used: NDArray[np.int64],
    mean_deadline_s: float,
    acc: NDArray[np.float64],
) -> int:
    """Draw one of the seven moves and apply it to the candidate (a move that does not fit
    the visited count changes a speed level instead); returns the new visited count."""
    dist_m = problem.dist_m
    levels_ms = problem.levels_ms
    n = dist_m.shape[0] - 1
    move = _randint(state, 7)
    if move == 0 and nv >= 2:
        swap_move(perm, nv, state)
    elif move == 1 and nv >= 2:
        insert_move(perm, nv, state)
    elif move == 2 and nv >= 3:
        reverse_move(perm, nv, state)
    elif move == 3 and nv >= 1:
        nv = skip_move(perm, lvl, nv, state)
    elif move == 4 and nv < n:
        nv = unskip_move(
            problem, perm, lvl, nv, state, trial_perm, trial_lvl, used, mean_deadline_s, acc
        )
    elif move == 5 and 0 < nv < n:
        exchange_move(perm, nv, n, state)
    else:
        level_move(lvl, nv, levels_ms.size, state)
    return nv


# ---------------------------------------------------------------------------------------
# The annealing loop.


@jit
def start_point(
    problem: KernelProblem,
    perm: NDArray[np.int64],
    lvl: NDArray[np.int64],
    nv: int,
    used: NDArray[np.int64],
    mean_deadline_s: float,
    acc: NDArray[np.float64],
) -> tuple[float, int, int, float]:
    """Judge the start (``perm[:nv]`` at levels ``lvl``, clipped in place to what each leg's
    mass allows). Returns (its cost, and as the best so far: misses, skips and energy Wh,
    or n + 1, n + 1 and inf when it is not feasible)."""
    n = problem.dist_m.shape[0] - 1
    miss, late, e, ok = tour_eval(problem, perm, nv, lvl, used, mean_deadline_s, acc)
    lvl[: nv + 1] = used[: nv + 1]
    cost = _cost(miss, late, e, ok, n, nv, problem.budget_wh)
    if ok and e <= problem.budget_wh + ENERGY_TOL_WH:
        return cost, miss + n - nv, n - nv, e
    return cost, n + 1, n + 1, INF


@jit
def anneal_kernel(
    problem: KernelProblem,
    perm0: NDArray[np.int64],
    nv0: int,
    lvl0: NDArray[np.int64],
    iterations: int,
    t_start: float,
    t_end: float,
    seed: int,
    time_limit: float,
) -> tuple[NDArray[np.int64], int, NDArray[np.int64], int, int, float, int, int]:
    """Anneal from (perm0[:nv0], lvl0) by the cost of :func:`_cost`; lateness sums
    min(1, delay / mean deadline) over late stops, so a late visit costs less than a skip.
    Moves (:func:`propose`): swap, insert, 2-opt reversal, skip, unskip (at the best of up
    to 6 places), exchange of a visited and a skipped waypoint, speed level change.

    Returns (best perm, best visited count, best levels, misses, skipped, energy Wh,
    iterations run, moves accepted). The best is kept by the true objective among feasible
    tours only.
    """
    n = problem.dist_m.shape[0] - 1
    budget_wh = problem.budget_wh
    state = np.zeros(1, dtype=np.int64)
    state[0] = (seed % 2147483646) + 1
    mean_deadline_s = mean_deadline(problem)
    perm, lvl, nv = perm0.copy(), lvl0.copy(), nv0
    used = np.zeros(n + 1, dtype=np.int64)
    cand_perm, cand_lvl = perm.copy(), lvl.copy()
    trial_perm, trial_lvl = perm.copy(), lvl.copy()
    acc = np.zeros(TERMS)
    cost, best_m, best_s, best_e = start_point(problem, perm, lvl, nv, used, mean_deadline_s, acc)
    best_perm, best_lvl, best_nv = perm.copy(), lvl.copy(), nv
    temp = t_start
    alpha = (t_end / t_start) ** (1.0 / max(iterations, 1))
    start_clock = now()
    accepted = work = next_check = it = 0
    for step in range(iterations):
        it = step
        work += nv + 1
        if work >= next_check:
            next_check = work + CHECK_EVERY
            if out_of_time(start_clock, time_limit):
                break
        cand_perm[:] = perm
        cand_lvl[:] = lvl
        cand_visited = propose(
            problem,
            cand_perm,
            cand_lvl,
            nv,
            state,
            trial_perm,
            trial_lvl,
            used,
            mean_deadline_s,
            acc,
        )
        cm, cl, ce, cok = tour_eval(
            problem, cand_perm, cand_visited, cand_lvl, used, mean_deadline_s, acc
        )
        cand_lvl[: cand_visited + 1] = used[: cand_visited + 1]
        ccost = _cost(cm, cl, ce, cok, n, cand_visited, budget_wh)
        delta = ccost - cost
        if delta <= 0 or _rand(state) < np.exp(-delta / temp):
            perm[:] = cand_perm
            lvl[:] = cand_lvl
            nv, cost = cand_visited, ccost
            accepted += 1
            skipped = n - nv
            feas = cok and ce <= budget_wh + ENERGY_TOL_WH
            if feas and better(cm + skipped, skipped, ce, best_m, best_s, best_e):
                best_m, best_s, best_e = cm + skipped, skipped, ce
                best_perm[:] = perm
                best_lvl[:] = lvl
                best_nv = nv
        temp *= alpha
    return best_perm, best_nv, best_lvl, best_m, best_s, best_e, it + 1, accepted
