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
from uavplan.solvers._kernels.common import (
    CHECK_EVERY,
    INF,
    KernelProblem,
    now,
    out_of_time,
    power_row,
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
from uavplan.solvers._kernels.legs import hold_s, landing_wh, leg_times_s, leg_wh, stop_wh
from uavplan.solvers._kernels.tour import return_leg_wh
from uavplan.tolerances import ENERGY_TOL_WH

BOUND_SLACK = 1e-11
"""Relative amount by which a flight-timed bound of the energy still to come is lowered, so
that summing it in another order than the plan's legs never rounds it above them."""


@jit
def leg_row(
    problem: KernelProblem,
    mass_kg: float,
    length_m: float,
    row: NDArray[np.float64],
    leg_e: NDArray[np.float64],
    arrive_dt: NDArray[np.float64],
    ready_dt: NDArray[np.float64],
) -> None:
    """Per speed level ``k``, one leg of ``length_m`` m at ``mass_kg`` kg: its energy
    ``leg_e[k]`` (Wh; inf for a level the mass does not allow or, under cruise timing, one a
    faster level costs no more per metre than) and the offsets (s) of its arrival and of the
    start of the hold (:func:`.legs.leg_times_s`). ``row`` is scratch for the powers."""
    power_row(
        problem.power_kind,
        problem.power_params,
        mass_kg,
        problem.levels_ms,
        problem.max_takeoff_kg,
        row,
        not problem.flight,
    )
    for k in range(problem.levels_ms.size):
        if row[k] == INF:
            leg_e[k] = INF
            continue
        v = problem.levels_ms[k]
        leg_e[k] = leg_wh(problem, mass_kg, length_m, v, row[k])
        arrive_dt[k], ready_dt[k] = leg_times_s(problem, length_m, v)


@jit
def extend_labels(
    pool: NDArray[np.float64],
    a0: int,
    a1: int,
    leg_e: NDArray[np.float64],
    arrive_dt: NDArray[np.float64],
    ready_dt: NDArray[np.float64],
    deadline: float,
    stop_e: float,
    hold: float,
    rest_wh: float,
    budget_wh: float,
    cand: NDArray[np.float64],
) -> int:
    """Write to ``cand`` every label ``pool[a0:a1]`` extended by the leg of :func:`leg_row`
    at each level of finite energy, arriving against ``deadline`` (s), then the stop:
    ``stop_e`` Wh and a hold of ``hold`` s. Candidates whose energy plus ``rest_wh`` (a
    bound of the energy still to come) exceeds the budget are dropped. ``cand`` must have
    room. Returns the candidate count."""
    nc = 0
    for a in range(a0, a1):
        for k in range(leg_e.size):
            if leg_e[k] == INF:
                continue
            t = pool[a, T]
            m2 = pool[a, M]
            if t + arrive_dt[k] > deadline:
                m2 += 1.0
            e2 = (pool[a, E] + leg_e[k]) + stop_e
            if e2 + rest_wh > budget_wh + ENERGY_TOL_WH:
                continue
            cand[nc, M] = m2
            cand[nc, T] = (t + ready_dt[k]) + hold
            cand[nc, E] = e2
            cand[nc, PAR] = a
            cand[nc, LVL] = k
            nc += 1
    return nc


@jit
def rest_bounds_wh(
    problem: KernelProblem, order: NDArray[np.int64], nv: int, row: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Under flight timing, per position ``s`` of ``order[:nv]``: the least energy (Wh) of
    the flight after the stop at ``order[s]`` (each later leg at its level of least energy,
    the later stops, the return and the landing), lowered by :data:`BOUND_SLACK`; inf when a
    later leg has no level its mass allows. The masses are those of this order, exactly."""
    acc = np.zeros(TERMS)
    nm = mass_begin(acc, problem.takeoff_kg)
    leg_kg = np.empty(nv + 1)  # mass on the leg into position s (nv: the return)
    leg_kg[0] = mass_value(acc, nm)
    for s in range(nv):
        nm = mass_add(acc, nm, -problem.payload_kg[order[s] + 1])
        leg_kg[s + 1] = mass_value(acc, nm)
    rest = np.empty(max(nv, 1))
    if nv == 0:
        return rest
    last = order[nv - 1] + 1
    e_home = return_leg_wh(problem, leg_kg[nv], problem.dist_m[last, 0], row)[0]
    acc_wh = e_home + landing_wh(problem, leg_kg[nv])
    rest[nv - 1] = acc_wh
    for s in range(nv - 2, -1, -1):
        here = order[s] + 1
        there = order[s + 1] + 1
        e_leg = return_leg_wh(problem, leg_kg[s + 1], problem.dist_m[here, there], row)[0]
        acc_wh = acc_wh + (e_leg + stop_wh(problem, there, leg_kg[s + 1], leg_kg[s + 2]))
        rest[s] = acc_wh
    for s in range(nv):
        rest[s] = rest[s] * (1.0 - BOUND_SLACK)
    return rest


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
    per metre of the lightest mass still to come breaks the budget; under flight timing every
    level is tried and the bound is the least energy of the rest of this order
    (:func:`rest_bounds_wh`). Returns (found, misses among visited, energy Wh, levels per
    leg, labels created, cut by ``time_limit``); a cut run has found nothing.
    """
    power_kind = problem.power_kind
    power_params = problem.power_params
    dist_m = problem.dist_m
    payload_kg = problem.payload_kg
    levels_ms = problem.levels_ms
    max_takeoff_kg = problem.max_takeoff_kg
    budget_wh = problem.budget_wh
    n = dist_m.shape[0] - 1
    nlev = levels_ms.size
    row = np.empty(nlev)
    leg_e = np.empty(nlev)
    arrive_dt = np.empty(nlev)
    ready_dt = np.empty(nlev)
    pool = new_pool(64)
    pool[0, T] = problem.start_s  # the start label: after the take-off
    pool[0, E] = problem.start_wh
    cand = np.empty((4 * nlev, NCOL))
    off = np.zeros(nv + 2, dtype=np.int64)  # step s holds labels [off[s], off[s + 1])
    off[1] = 1
    used = 1
    created = 1
    acc = np.zeros(TERMS)
    scratch = np.zeros(TERMS)
    nm = mass_begin(acc, problem.takeoff_kg)
    mass = mass_value(acc, nm)
    prev = 0
    out = np.zeros(nv + 1, dtype=np.int64)
    rest = rest_bounds_wh(problem, order, nv, row) if problem.flight else np.empty(0)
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
        leg_row(problem, mass, dist_m[prev, node], row, leg_e, arrive_dt, ready_dt)
        nm = mass_add(acc, nm, -payload_kg[node])
        m_next = mass_value(acc, nm)
        if problem.flight:
            lb_rest = rest[s]
        else:
            # the rest of the flight may drop more parcels: the lightest mass ahead
            nl = mass_copy(acc, nm, scratch)
            for q in range(s + 1, nv):
                if payload_kg[order[q] + 1] > 0:
                    nl = mass_add(scratch, nl, -payload_kg[order[q] + 1])
            m_lb = mass_value(scratch, nl)
            lb_rest, bound_level = home_bound_wh(
                power_kind, power_params, m_lb, levels_ms, max_takeoff_kg, dist_m[node, 0], row
            )
            if bound_level < 0:
                lb_rest, bound_level = home_bound_wh(
                    power_kind,
                    power_params,
                    m_next,
                    levels_ms,
                    max_takeoff_kg,
                    dist_m[node, 0],
                    row,
                )
        cand = grow(cand, 0, (off[s + 1] - off[s]) * nlev)
        nc = extend_labels(
            pool,
            off[s],
            off[s + 1],
            leg_e,
            arrive_dt,
            ready_dt,
            problem.deadline_s[node],
            stop_wh(problem, node, mass, m_next),
            hold_s(problem, node),
            lb_rest,
            budget_wh,
            cand,
        )
        created += nc
        keep = pareto_keep(cand, nc, n)
        if keep.size == 0:
            return False, 0, INF, out, created, False
        pool, used = store(pool, used, cand, keep, order[s])
        off[s + 2] = used
        mass = m_next
        prev = node
    e_home, home_level = return_leg_wh(problem, mass, dist_m[prev, 0], row)
    land = landing_wh(problem, mass)
    best = -1
    bm = n + 1
    be = INF
    for a in range(off[nv], off[nv + 1]):
        e_tot = (pool[a, E] + e_home) + land
        m = int(pool[a, M])
        if e_tot <= budget_wh + ENERGY_TOL_WH and (m < bm or (m == bm and e_tot < be)):
            best = a
            bm = m
            be = e_tot
    if best < 0:
        return False, 0, INF, out, created, False
    trace_back(pool, best, np.empty(nv, dtype=np.int64), out)
    out[nv] = home_level
    return True, bm, be, out, created, False
