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
its order by :func:`uavplan.solvers._kernels.speeds.speeds_kernel`; the tables only steer.

Randomness is a Park-Miller stream seeded by ``seed``, and the search stops after a given
number of candidate evaluations, so the same seed gives the same plan on any machine,
compiled or not; a wall-clock limit only guards against a slow machine.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.solvers._kernels.common import INF, KernelProblem, better, now
from uavplan.solvers._kernels.ils_moves import (
    mv_remove,
    mv_reverse,
    scan_exchange,
    scan_insert,
    scan_join,
    scan_relocate,
    scan_remove,
    scan_speed,
)
from uavplan.solvers._kernels.ils_tables import (
    GRID,
    NEAR,
    RESTART_AFTER,
    exact_eval,
    full_score,
    mass_tables,
    randint,
    table_prefix,
)
from uavplan.solvers._kernels.speeds import speeds_kernel
from uavplan.tolerances import ENERGY_TOL_WH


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
def ils_kernel(
    problem: KernelProblem,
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
    power_kind = problem.power_kind
    power_params = problem.power_params
    dist_m = problem.dist_m
    payload_kg = problem.payload_kg
    deadline_s = problem.deadline_s
    service_s = problem.service_s
    levels_ms = problem.levels_ms
    max_takeoff_kg = problem.max_takeoff_kg
    takeoff_kg = problem.takeoff_kg
    budget_wh = problem.budget_wh
    n = dist_m.shape[0] - 1
    nlev = levels_ms.size
    state = np.zeros(1, dtype=np.int64)
    state[0] = (seed % 2147483646) + 1
    # the lightest and heaviest carried mass any flight can have
    m_lo = takeoff_kg
    m_hi = takeoff_kg
    for j in range(1, n + 1):
        if payload_kg[j] > 0:
            m_lo -= payload_kg[j]
        else:
            m_hi -= payload_kg[j]
    m_hi = max(m_hi, m_lo + 1e-6)
    epm, hov, topc, retc, nd = mass_tables(
        power_kind,
        power_params,
        levels_ms,
        max_takeoff_kg,
        m_lo,
        m_hi,
    )
    inv_step = (GRID - 1) / (m_hi - m_lo)
    tb = (
        dist_m,
        payload_kg,
        deadline_s,
        service_s,
        1.0 / levels_ms,
        epm,
        hov,
        topc,
        retc,
        budget_wh,
        m_lo,
        inv_step,
    )
    near = nearest(dist_m, min(NEAR, n - 1) if n > 1 else 0)
    pre = (
        np.zeros(n + 1),
        np.zeros(n + 1),
        np.zeros(n + 1, dtype=np.int64),
        np.zeros(n + 1),
    )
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
    cur_m, cur_e = full_score(tb, perm, nv, nlv, takeoff_kg)
    # the best, judged exactly
    best_perm = perm.copy()
    best_nlv = nlv.copy()
    best_nv = nv
    best_lvl = np.zeros(n + 1, dtype=np.int64)
    best_m, best_s, best_e = n + 1, n + 1, INF
    m_ex, e_ex, ok_ex = exact_eval(problem, perm, nv, nlv, best_lvl)
    if ok_ex and e_ex <= budget_wh + ENERGY_TOL_WH:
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
            table_prefix(tb, perm, nv, nlv, takeoff_kg, pre)
            for q in range(n):
                posof[perm[q]] = q
            for step in range(7):
                if evals >= evaluations or (time_limit > 0 and now() - clock > time_limit):
                    stopped = evals < evaluations
                    break
                got = -1
                if step == 0:
                    ev, got, cm, ce = scan_relocate(
                        tb,
                        pre,
                        perm,
                        nv,
                        nlv,
                        cur_m,
                        cur_e,
                        1,
                        1,
                        near,
                        posof,
                        cand,
                        out,
                        state,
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
                        tb,
                        pre,
                        perm,
                        nv,
                        nlv,
                        cur_m,
                        cur_e,
                        2,
                        3,
                        near,
                        posof,
                        cand,
                        out,
                        state,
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
                problem,
                perm,
                nv,
                max(remaining, 1e-6) if time_limit > 0 else 0.0,
            )
            if found:
                for pos in range(nv):
                    nlv[perm[pos] + 1] = slv[pos]
            m_ex, e_ex, ok_ex = exact_eval(problem, perm, nv, nlv, used)
            if (
                ok_ex
                and e_ex <= budget_wh + ENERGY_TOL_WH
                and better(m_ex + n - nv, n - nv, e_ex, best_m, best_s, best_e)
            ):
                best_m, best_s, best_e = m_ex + n - nv, n - nv, e_ex
                best_perm[:] = perm
                best_nlv[:] = nlv
                best_nv = nv
                best_lvl[:] = used
                bests += 1
                stale = 0
            cur_m, cur_e = full_score(tb, perm, nv, nlv, takeoff_kg)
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
            walk_m, _ = full_score(tb, walk_perm, walk_nv, walk_nlv, takeoff_kg)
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
        cur_m, cur_e = full_score(tb, perm, nv, nlv, takeoff_kg)
        evals += 1
    return (
        best_perm,
        best_nv,
        best_lvl,
        best_m,
        best_s,
        best_e,
        evals,
        kicks,
        bests,
        stopped,
    )
