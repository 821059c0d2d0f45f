"""Compiled kernels of the iterated local search (numba, with a pure-Python fallback).

Same conventions as :mod:`uavplan.solvers._kernels` (node 0 the depot, node ``i + 1``
waypoint ``i``, levels indices into the increasing speed levels). A solution is a
permutation ``perm`` of the waypoints whose first ``nv`` entries are flown in that order
(the rest skipped) and a speed level per waypoint, ``nlv[node]``, for the leg into it; the
return leg flies at the level of least energy.

Inside the search a candidate is judged with screening tables
(:mod:`uavplan.solvers._kernels.ils_tables`, judged by
:mod:`uavplan.solvers._kernels.ils_judge`): per level, the energy of a leg per metre (Wh/m)
and, under flight timing, its intercept (Wh), and hover energy per second (Wh/s), on a grid
of :data:`~uavplan.solvers._kernels.ils_tables.GRID` carried masses between the lightest and
the heaviest mass any flight can have, linearly interpolated, and per grid cell the fastest
level allowed at both ends of the cell (so the tables never pick a level the thrust limit
forbids). Every plan that may become the best gets its speeds re-optimised for its order by
:func:`uavplan.solvers._kernels.speeds.speeds_kernel` and is re-judged exactly
(:func:`~uavplan.solvers._kernels.ils_judge.exact_eval`, the evaluator's arithmetic under
the problem's timing); the tables only steer.

Randomness is a Park-Miller stream seeded by ``seed``, and the search stops after a given
number of candidate evaluations, so the same seed gives the same plan on any machine,
compiled or not; a wall-clock limit only guards against a slow machine (the clock is read
once every :data:`CLOCK_EVERY` evaluations, :func:`clock_due`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.solvers._kernels.common import INF, KernelProblem, better, jit_inline, now
from uavplan.solvers._kernels.ils_judge import exact_eval, full_score, table_prefix
from uavplan.solvers._kernels.ils_moves import (
    mv_remove,
    mv_reverse,
    scan_join,
    scan_relocate,
    scan_remove,
    scan_skipped,
    scan_speed,
)
from uavplan.solvers._kernels.ils_tables import (
    NEAR,
    RESTART_AFTER,
    Prefix,
    Screen,
    randint,
    screen_tables,
)
from uavplan.solvers._kernels.speeds import speeds_kernel
from uavplan.tolerances import ENERGY_TOL_WH

CLOCK_EVERY = 256
"""Candidate evaluations between two readings of the wall clock for the time limit: a
reading leaves compiled code for the interpreter (about 0.65 us), and the descent would
otherwise read it before each of its seven neighbourhoods, some 60 times in the 2 000
evaluations of exact's incumbent search at n = 10. 256 evaluations take well under 10 ms
even at n = 100, so the limit still stops the search within that of its time."""


@jit_inline
def clock_due(next_read: NDArray[np.int64], evals: int) -> bool:
    """Whether the time limit's clock is to be read at ``evals`` evaluations (then the next
    reading is due :data:`CLOCK_EVERY` later; ``next_read[0]`` holds when)."""
    if evals < next_read[0]:
        return False
    next_read[0] = evals + CLOCK_EVERY
    return True


@jit
def nearest(dist_m: NDArray[np.float64], k: int) -> NDArray[np.int64]:
    """The ``k`` nearest waypoints (indices) of every node, the depot's (row 0) too."""
    n = dist_m.shape[0] - 1
    near = np.zeros((n + 1, max(k, 1)), dtype=np.int64)
    best_d = np.empty(max(k, 1))
    best_i = np.empty(max(k, 1), dtype=np.int64)
    for i in range(n + 1):
        # the first k of a stable sort by distance (ties: the lower index first), kept by
        # insertion in O(n k) rather than sorting the whole row
        for q in range(k):
            best_d[q] = INF
            best_i[q] = n + 1
        for j in range(n):
            d = INF if j == i - 1 else dist_m[i, j + 1]
            if k == 0 or not (d < best_d[k - 1] or (d == best_d[k - 1] and j < best_i[k - 1])):
                continue
            pos = k - 1
            while pos > 0 and (
                d < best_d[pos - 1] or (d == best_d[pos - 1] and j < best_i[pos - 1])
            ):
                best_d[pos] = best_d[pos - 1]
                best_i[pos] = best_i[pos - 1]
                pos -= 1
            best_d[pos] = d
            best_i[pos] = j
        for q in range(k):
            near[i, q] = best_i[q]
    return near


@jit
def screen_for(problem: KernelProblem, mode: NDArray[np.float64]) -> Screen:
    """The screening tables over the lightest to the heaviest carried mass any flight of
    ``problem`` can have (``mode``: :func:`~uavplan.solvers._kernels.ils_tables.timing_mode`)."""
    m_lo = problem.takeoff_kg
    m_hi = problem.takeoff_kg
    for j in range(1, problem.payload_kg.size):
        if problem.payload_kg[j] > 0:
            m_lo -= problem.payload_kg[j]
        else:
            m_hi -= problem.payload_kg[j]
    return screen_tables(problem, m_lo, max(m_hi, m_lo + 1e-6), mode)


@jit
def neighbourhood(
    step: int,
    sc: Screen,
    pre: Prefix,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    cur_m: int,
    cur_e: float,
    near: NDArray[np.int64],
    posof: NDArray[np.int64],
    cand: NDArray[np.int64],
    out: NDArray[np.int64],
    state: NDArray[np.int64],
) -> tuple[int, int, int, float]:
    """Scan the descent's neighbourhood ``step`` (0-6, see :func:`ils_kernel`) of the current
    solution; returns (evaluations, the visited count of the candidate written to ``out`` or
    -1 if none helps, its misses, its energy Wh)."""
    if step in (0, 3):
        seg_lo, seg_hi = (1, 1) if step == 0 else (2, 3)
        return scan_relocate(
            sc, pre, perm, nv, nlv, cur_m, cur_e, seg_lo, seg_hi, near, posof, cand, out, state
        )
    if step in (1, 5):
        return scan_skipped(sc, pre, perm, nv, nlv, cur_m, cur_e, step == 1, cand, out, state)
    if step in (2, 4):
        return scan_join(
            sc, pre, perm, nv, nlv, cur_m, cur_e, step == 2, near, posof, cand, out, state
        )
    ev, got, cm, ce = scan_remove(sc, pre, perm, nv, nlv, cur_m, cur_e, cand, out)
    if got < 0:
        ev2, changed, cm, ce = scan_speed(sc, pre, perm, nv, nlv, cur_m, cur_e)
        ev += ev2
        if changed:
            got = nv
            out[:] = perm
    return ev, got, cm, ce


@jit
def descend(
    sc: Screen,
    near: NDArray[np.int64],
    pre: Prefix,
    work: tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]],
    perm: NDArray[np.int64],
    nlv: NDArray[np.int64],
    cur: tuple[int, int, float],
    evals: int,
    budget: tuple[int, float, float, NDArray[np.int64]],
    takeoff_kg: float,
) -> tuple[int, int, float, int, bool]:
    """Take the first move of the neighbourhoods 0-6, in order, that improves the current
    solution (``perm``, ``nlv`` and ``cur``: visited count, misses, energy Wh; take-off
    mass ``takeoff_kg``), until none does or the budget (evaluations, start of the clock,
    time limit s, when the clock is next read: :func:`clock_due`) runs out; ``work``
    holds the waypoints' positions, two candidate buffers and the random state. Returns the
    new (visited count, misses, energy Wh), the evaluations made so far and whether the time
    limit stopped it."""
    posof, cand, out, state = work
    nv, cur_m, cur_e = cur
    evaluations, clock, time_limit, next_read = budget
    stopped = False
    improved = True
    while improved and not stopped:
        improved = False
        table_prefix(sc, perm, nv, nlv, takeoff_kg, pre)
        for q in range(perm.size):
            posof[perm[q]] = q
        for step in range(7):
            if evals >= evaluations or (
                time_limit > 0 and clock_due(next_read, evals) and now() - clock > time_limit
            ):
                stopped = evals < evaluations
                break
            ev, got, cm, ce = neighbourhood(
                step, sc, pre, perm, nv, nlv, cur_m, cur_e, near, posof, cand, out, state
            )
            evals += ev
            if got >= 0:
                perm[:] = out
                nv = got
                cur_m, cur_e = cm, ce
                improved = True
                break
    return nv, cur_m, cur_e, evals, stopped


@jit
def judge_exactly(
    problem: KernelProblem,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    used: NDArray[np.int64],
    spare: tuple[NDArray[np.int64], NDArray[np.int64]],
    time_left: float,
) -> tuple[int, float, bool]:
    """Give ``perm[:nv]`` its best speeds (:func:`speeds_kernel`, into ``nlv``) and judge it
    exactly (:func:`exact_eval`, the levels flown into ``used``); returns (misses among
    visited, energy Wh, every leg flyable). Under flight timing the levels it had are kept
    when they judge better; ``spare`` is scratch of the sizes of ``nlv`` and ``used``."""
    found, _, _, slv, _, _ = speeds_kernel(problem, perm, nv, time_left)
    if not found:
        return exact_eval(problem, perm, nv, nlv, used)
    old_nlv, old_used = spare
    m0, e0, ok0 = 0, INF, False
    if problem.flight:
        old_nlv[:] = nlv
        m0, e0, ok0 = exact_eval(problem, perm, nv, nlv, old_used)
    for pos in range(nv):
        nlv[perm[pos] + 1] = slv[pos]
    m_ex, e_ex, ok_ex = exact_eval(problem, perm, nv, nlv, used)
    if problem.flight and ok0 and e0 <= problem.budget_wh + ENERGY_TOL_WH:
        if not (ok_ex and e_ex <= problem.budget_wh + ENERGY_TOL_WH) or better(
            m0, 0, e0, m_ex, 0, e_ex
        ):
            nlv[:] = old_nlv
            used[:] = old_used
            return m0, e0, ok0
    return m_ex, e_ex, ok_ex


@jit
def kick(
    perm: NDArray[np.int64],
    nlv: NDArray[np.int64],
    walk: tuple[NDArray[np.int64], NDArray[np.int64], int],
    cand: NDArray[np.int64],
    state: NDArray[np.int64],
) -> int:
    """Restart ``perm`` and ``nlv`` from the walk (its order, levels and visited count), skip
    1 to max(2, nv / 8) random visited waypoints and reverse a random segment; returns the
    visited count."""
    walk_perm, walk_nlv, nv = walk
    perm[:] = walk_perm
    nlv[:] = walk_nlv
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
    return nv


@jit
def start_levels(
    perm0: NDArray[np.int64], nv0: int, lvl0: NDArray[np.int64], nlev: int
) -> NDArray[np.int64]:
    """Level per node for the leg into it: ``lvl0`` per leg of ``perm0[:nv0]``, the top
    level for the skipped waypoints."""
    nlv = np.full(perm0.size + 1, nlev - 1, dtype=np.int64)
    for pos in range(nv0):
        nlv[perm0[pos] + 1] = lvl0[pos]
    return nlv


@jit
def ils_kernel(
    problem: KernelProblem,
    perm0: NDArray[np.int64],
    nv0: int,
    lvl0: NDArray[np.int64],
    evaluations: int,
    seed: int,
    time_limit: float,
    mode: NDArray[np.float64],
) -> tuple[NDArray[np.int64], int, NDArray[np.int64], int, int, float, int, int, int, bool]:
    """Iterated local search from ``perm0[:nv0]`` flown at ``lvl0`` (per leg); ``mode`` is
    the problem's timing marker (:func:`~uavplan.solvers._kernels.ils_tables.timing_mode`).

    Descent (:func:`descend`): the neighbourhoods in the order relocate one waypoint,
    exchange a visited and a skipped one, 2-opt, relocate two or three, swap, insert a
    skipped one, then remove one or change a leg's level; the first that improves (misses,
    skipped, energy) is taken, until none does (order moves first: after a kick the order is
    repaired before the skipped waypoints come back). Kick (:func:`kick`); the walk goes on
    from a local optimum that misses no more than the walk's, and restarts from the best
    after :data:`RESTART_AFTER` kicks without a new best. Every local optimum that may beat
    the best is judged exactly with its best speeds (:func:`judge_exactly`). Stops after
    ``evaluations`` candidate evaluations (or ``time_limit`` s, when > 0).

    Returns (best perm, visited count, levels per leg, misses, skipped, energy Wh,
    evaluations made, kicks, new bests, stopped by the time limit)."""
    n = perm0.size
    sc = screen_for(problem, mode)
    near = nearest(problem.dist_m, min(NEAR, n - 1) if n > 1 else 0)
    pre = (np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1, dtype=np.int64), np.zeros(n + 1))
    state = np.full(1, (seed % 2147483646) + 1, dtype=np.int64)
    work = (np.zeros(n, dtype=np.int64), perm0.copy(), perm0.copy(), state)
    spare = (np.zeros(n + 1, dtype=np.int64), np.zeros(n + 1, dtype=np.int64))
    used = np.zeros(n + 1, dtype=np.int64)
    perm = perm0.copy()
    nv = nv0
    nlv = start_levels(perm0, nv0, lvl0, problem.levels_ms.size)
    cur_m, cur_e = full_score(sc, perm, nv, nlv, problem.takeoff_kg)
    best_perm, best_nlv, best_nv, best_lvl = perm.copy(), nlv.copy(), nv, np.zeros_like(used)
    best = (n + 1, n + 1, INF)
    m_ex, e_ex, ok_ex = exact_eval(problem, perm, nv, nlv, best_lvl)
    if ok_ex and e_ex <= problem.budget_wh + ENERGY_TOL_WH:
        best = (m_ex + n - nv, n - nv, e_ex)
    walk_perm, walk_nlv, walk_nv, walk_m = perm.copy(), nlv.copy(), nv, cur_m
    evals = kicks = bests = stale = 0
    clock = now()
    next_read = np.zeros(1, dtype=np.int64)  # the first check reads the clock
    while True:
        nv, cur_m, cur_e, evals, stopped = descend(
            sc, near, pre, work, perm, nlv, (nv, cur_m, cur_e), evals,
            (evaluations, clock, time_limit, next_read), problem.takeoff_kg,
        )  # fmt: skip
        if better(cur_m, n - nv, cur_e, best[0], best[1], best[2] + 1e-9 * best[2]):
            time_left = max(time_limit - (now() - clock), 1e-6) if time_limit > 0 else 0.0
            m_ex, e_ex, ok_ex = judge_exactly(problem, perm, nv, nlv, used, spare, time_left)
            if (
                ok_ex
                and e_ex <= problem.budget_wh + ENERGY_TOL_WH
                and better(m_ex + n - nv, n - nv, e_ex, best[0], best[1], best[2])
            ):
                best = (m_ex + n - nv, n - nv, e_ex)
                best_perm[:], best_nlv[:], best_lvl[:], best_nv = perm, nlv, used, nv
                bests += 1
                stale = 0
            cur_m, cur_e = full_score(sc, perm, nv, nlv, problem.takeoff_kg)
        if stopped or evals >= evaluations:
            break
        if time_limit > 0 and clock_due(next_read, evals) and now() - clock > time_limit:
            stopped = True
            break
        stale += 1  # acceptance, and a restart from the best when the walk goes stale
        if cur_m <= walk_m:
            walk_perm[:], walk_nlv[:], walk_nv, walk_m = perm, nlv, nv, cur_m
        if stale >= RESTART_AFTER:
            stale = 0
            walk_perm[:], walk_nlv[:], walk_nv = best_perm, best_nlv, best_nv
            walk_m, _ = full_score(sc, walk_perm, walk_nv, walk_nlv, problem.takeoff_kg)
        kicks += 1
        nv = kick(perm, nlv, (walk_perm, walk_nlv, walk_nv), work[1], state)
        cur_m, cur_e = full_score(sc, perm, nv, nlv, problem.takeoff_kg)
        evals += 1
    return best_perm, best_nv, best_lvl, best[0], best[1], best[2], evals, kicks, bests, stopped
