"""Best speed levels for a fixed order: a label-setting DP along the chain."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import (
    TERMS,
    mass_add,
    mass_begin,
    mass_copy,
    mass_value,
)
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels.common import (
    CHECK_EVERY,
    INF,
    KernelProblem,
    now,
    out_of_time,
    power_row,
    top_level,
)
from uavplan.solvers._kernels.labels import (
    LVL,
    NCOL,
    PAR,
    E,
    M,
    T,
    grow,
    home_bound_wh,
    new_pool,
    pareto_keep,
    store,
    trace_back,
)
from uavplan.solvers._kernels.legs import landing_wh, leg_times_s, leg_wh, stop_wh
from uavplan.solvers._kernels.tour import flight_stop, return_leg_wh
from uavplan.tolerances import ENERGY_TOL_WH

LEG, ARRIVE, READY = 0, 1, 2
"""Rows of a step's table per speed level: the leg's energy (Wh), the offsets (s) of its
arrival and of the start of the hold."""
BOUND_SLACK = 1e-11
"""Relative amount by which a flight-timed bound of the energy still to come is lowered, so
that summing it in another order than the plan's legs never rounds it above them."""


@jit
def step_costs(
    problem: KernelProblem,
    order: NDArray[np.int64],
    s: int,
    nv: int,
    mass: float,
    acc: NDArray[np.float64],
    nm: int,
    legs: NDArray[np.float64],
    rest: NDArray[np.float64],
    scratch: NDArray[np.float64],
    row: NDArray[np.float64],
    per_level: NDArray[np.float64],
) -> tuple[float, float, float]:
    """The costs of step ``s``: the leg into ``order[s]`` at ``mass`` kg and its stop (the
    carried mass after it in ``acc[:nm]``). Fills per speed level ``k`` the leg's energy
    ``per_level[LEG, k]`` (Wh; inf for a level the mass does not allow or, under cruise
    timing, one a faster level costs no more per metre than) and the offsets (s) of its
    arrival and of the start of the hold, ``per_level[ARRIVE, k]`` and
    ``per_level[READY, k]`` (:func:`.legs.leg_times_s`); returns (the stop's energy Wh, its hold
    s, a bound of the energy Wh after it: :func:`lightest_home_wh` or ``rest[s]``). Under
    flight timing the energies are ``legs[s]`` (:func:`flight_tables`)."""
    levels_ms = problem.levels_ms
    node = order[s] + 1
    length_m = problem.dist_m[order[s - 1] + 1 if s > 0 else 0, node]
    m_next = mass_value(acc, nm)
    flight = problem.flight
    power_row(
        problem.power_kind,
        problem.power_params,
        mass,
        levels_ms,
        problem.max_takeoff_kg,
        row,
        not flight,
    )
    for k in range(levels_ms.size):
        v = levels_ms[k]
        if row[k] == INF:
            per_level[LEG, k] = INF
        elif flight:
            per_level[LEG, k] = legs[s, k]
            per_level[ARRIVE, k], per_level[READY, k] = leg_times_s(problem, length_m, v)
        else:
            per_level[LEG, k] = row[k] * length_m / v / 3600.0
            per_level[ARRIVE, k] = per_level[READY, k] = length_m / v
    if flight:
        stop_e, hold = flight_stop(problem, node, mass, m_next)
        return stop_e, hold, rest[s]
    hold = problem.service_s[node]
    stop_e = 0.0
    if hold > 0:
        stop_e = power_at(problem.power_kind, problem.power_params, mass, 0.0) * hold / 3600.0
    return stop_e, hold, lightest_home_wh(problem, order, s, nv, acc, nm, m_next, scratch, row)


@jit
def extend_labels(
    pool: NDArray[np.float64],
    a0: int,
    a1: int,
    per_level: NDArray[np.float64],
    deadline: float,
    stop_e: float,
    hold: float,
    rest_wh: float,
    budget_wh: float,
    cand: NDArray[np.float64],
) -> int:
    """Write to ``cand`` every label ``pool[a0:a1]`` extended by the leg of ``per_level``
    (:func:`step_costs`) at each level of finite energy, arriving against ``deadline`` (s),
    then the stop: ``stop_e`` Wh and a hold of ``hold`` s. Candidates whose energy plus
    ``rest_wh`` (a bound of the energy still to come) exceeds the budget are dropped.
    ``cand`` must have room. Returns the candidate count."""
    nc = 0
    for a in range(a0, a1):
        for k in range(per_level.shape[1]):
            if per_level[LEG, k] == INF:
                continue
            t = pool[a, T]
            m2 = pool[a, M]
            if t + per_level[ARRIVE, k] > deadline:
                m2 += 1.0
            e2 = (pool[a, E] + per_level[LEG, k]) + stop_e
            if e2 + rest_wh > budget_wh + ENERGY_TOL_WH:
                continue
            cand[nc, M] = m2
            cand[nc, T] = (t + per_level[READY, k]) + hold
            cand[nc, E] = e2
            cand[nc, PAR] = a
            cand[nc, LVL] = k
            nc += 1
    return nc


@jit
def flight_tables(
    problem: KernelProblem, order: NDArray[np.int64], nv: int, row: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Under flight timing, for ``order[:nv]`` (whose masses are known exactly): the energy
    (Wh) of the leg into each position ``s`` at each speed level ``k``, ``legs[s, k]`` (inf
    for a level its mass does not allow), and per position the least energy of the flight
    after its stop (each later leg at its level of least energy, the later stops, the return
    and the landing), lowered by :data:`BOUND_SLACK` (inf when a later leg has no level)."""
    acc = np.zeros(TERMS)
    nm = mass_begin(acc, problem.takeoff_kg)
    leg_kg = np.empty(nv + 1)  # mass on the leg into position s (nv: the return)
    leg_kg[0] = mass_value(acc, nm)
    for s in range(nv):
        nm = mass_add(acc, nm, -problem.payload_kg[order[s] + 1])
        leg_kg[s + 1] = mass_value(acc, nm)
    legs = np.full((max(nv, 1), problem.levels_ms.size), INF)
    least = np.full(max(nv, 1), INF)
    for s in range(nv):
        top = top_level(
            problem.power_kind,
            problem.power_params,
            leg_kg[s],
            problem.levels_ms,
            problem.max_takeoff_kg,
        )
        length_m = problem.dist_m[order[s - 1] + 1 if s > 0 else 0, order[s] + 1]
        for k in range(top + 1):
            legs[s, k] = leg_wh(problem, leg_kg[s], length_m, problem.levels_ms[k], 0.0)
            least[s] = min(least[s], legs[s, k])
    rest = np.empty(max(nv, 1))
    if nv == 0:
        return legs, rest
    last = order[nv - 1] + 1
    e_home = return_leg_wh(problem, leg_kg[nv], problem.dist_m[last, 0], row)[0]
    acc_wh = e_home + landing_wh(problem, leg_kg[nv])
    rest[nv - 1] = acc_wh
    for s in range(nv - 2, -1, -1):
        there = order[s + 1] + 1
        acc_wh = acc_wh + (least[s + 1] + stop_wh(problem, there, leg_kg[s + 1], leg_kg[s + 2]))
        rest[s] = acc_wh
    for s in range(nv):
        rest[s] = rest[s] * (1.0 - BOUND_SLACK)
    return legs, rest


@jit
def lightest_home_wh(
    problem: KernelProblem,
    order: NDArray[np.int64],
    s: int,
    nv: int,
    acc: NDArray[np.float64],
    nm: int,
    m_next: float,
    scratch: NDArray[np.float64],
    row: NDArray[np.float64],
) -> float:
    """Under cruise timing, a bound (Wh) of the energy after the stop at ``order[s]``: the
    straight way home at the least energy per metre of the lightest mass still to come
    (the carried mass after the stop is ``acc[:nm]``, ``m_next`` kg; ``scratch`` holds the
    lighter one, ``row`` the powers), or of ``m_next`` when that mass allows no level."""
    payload_kg = problem.payload_kg
    nl = mass_copy(acc, nm, scratch)
    for q in range(s + 1, nv):
        if payload_kg[order[q] + 1] > 0:
            nl = mass_add(scratch, nl, -payload_kg[order[q] + 1])
    home_m = problem.dist_m[order[s] + 1, 0]
    for mass in (mass_value(scratch, nl), m_next):
        lb, level = home_bound_wh(
            problem.power_kind,
            problem.power_params,
            mass,
            problem.levels_ms,
            problem.max_takeoff_kg,
            home_m,
            row,
        )
        if level >= 0:
            return lb
    return INF


@jit
def best_label(
    pool: NDArray[np.float64], a0: int, a1: int, rest_wh: float, land_wh: float, budget_wh: float
) -> tuple[int, int, float]:
    """The label of ``pool[a0:a1]`` with the fewest misses, then the least energy, once the
    return leg (``rest_wh``) and the landing (``land_wh``) are added, within ``budget_wh``.
    Returns (its row or -1, its misses, its total energy Wh)."""
    best = -1
    bm = 0
    be = INF
    for a in range(a0, a1):
        e_tot = (pool[a, E] + rest_wh) + land_wh
        m = int(pool[a, M])
        if e_tot <= budget_wh + ENERGY_TOL_WH and (best < 0 or m < bm or (m == bm and e_tot < be)):
            best = a
            bm = m
            be = e_tot
    return best, bm, be


@jit
def speeds_kernel(
    problem: KernelProblem,
    order: NDArray[np.int64],
    nv: int,
    time_limit: float,
) -> tuple[bool, int, float, NDArray[np.int64], int, bool]:
    """Levels for the legs of ``order[:nv]`` that minimize (misses, energy) within budget.

    Labels (misses, time, energy) after each stop are kept Pareto-optimal. Under cruise
    timing speeds slower than a level that is faster and no more costly per metre are never
    tried, and a label is dropped when even flying straight home from it at the least energy
    per metre of the lightest mass still to come breaks the budget
    (:func:`lightest_home_wh`); under flight timing every level is tried and the bound is the
    least energy of the rest of this order (:func:`flight_tables`). Returns (found, misses
    among visited, energy Wh, levels per leg, labels created, cut by ``time_limit``); a cut
    run has found nothing.
    """
    n = problem.dist_m.shape[0] - 1
    nlev = problem.levels_ms.size
    row = np.empty(nlev)
    per_level = np.empty((3, nlev))  # a step's leg per level: LEG, ARRIVE, READY
    pool = new_pool(64)
    pool[0, T] = problem.start_s  # the start label: after the take-off
    pool[0, E] = problem.start_wh
    cand = np.empty((4 * nlev, NCOL))
    off = np.zeros(nv + 2, dtype=np.int64)  # step s holds labels [off[s], off[s + 1])
    off[1] = used = created = 1
    acc, scratch = np.zeros(TERMS), np.zeros(TERMS)
    nm = mass_begin(acc, problem.takeoff_kg)
    mass = mass_value(acc, nm)
    out = np.zeros(nv + 1, dtype=np.int64)
    legs, rest = flight_tables(problem, order, nv, row) if problem.flight else (cand, row)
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
        nm = mass_add(acc, nm, -problem.payload_kg[node])
        stop_e, hold, lb_rest = step_costs(
            problem, order, s, nv, mass, acc, nm, legs, rest, scratch, row, per_level
        )
        cand = grow(cand, 0, (off[s + 1] - off[s]) * nlev)
        nc = extend_labels(
            pool,
            off[s],
            off[s + 1],
            per_level,
            problem.deadline_s[node],
            stop_e,
            hold,
            lb_rest,
            problem.budget_wh,
            cand,
        )
        created += nc
        keep = pareto_keep(cand, nc, n)
        if keep.size == 0:
            return False, 0, INF, out, created, False
        pool, used = store(pool, used, cand, keep, order[s])
        off[s + 2] = used
        mass = mass_value(acc, nm)
    last = order[nv - 1] + 1 if nv > 0 else 0
    e_home, home_level = return_leg_wh(problem, mass, problem.dist_m[last, 0], row)
    land = landing_wh(problem, mass)
    best, bm, be = best_label(pool, off[nv], off[nv + 1], e_home, land, problem.budget_wh)
    if best < 0:
        return False, 0, INF, out, created, False
    trace_back(pool, best, np.empty(nv, dtype=np.int64), out)
    out[nv] = home_level
    return True, bm, be, out, created, False
