"""Iterated local search, part 2: judging a candidate, with the screening tables
(:mod:`uavplan.solvers._kernels.ils_tables`) inside the search and exactly, with the
evaluator's arithmetic (:mod:`uavplan.solvers._kernels.legs`), for a plan that may become
the best (see :mod:`uavplan.solvers._kernels.ils`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import TERMS, mass_add, mass_begin, mass_value
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels.common import INF, KernelProblem, jit_inline, power_row, top_level
from uavplan.solvers._kernels.ils_tables import BIG, Prefix, Screen, cell_of
from uavplan.solvers._kernels.legs import (
    hold_s,
    landing_wh,
    leg_times_s,
    leg_wh,
    stop_wh,
)

# ---------------------------------------------------------------------------------------
# Screening with the tables.


@jit_inline
def lerp(tab: NDArray[np.float64], c: int, f: float, k: int) -> float:
    """``tab[., k]`` interpolated a fraction ``f`` of the way through grid cell ``c``."""
    return tab[c, k] + f * (tab[c + 1, k] - tab[c, k])


@jit
def short_leg(
    problem: KernelProblem, mass_kg: float, length_m: float, speed_ms: float
) -> tuple[float, float, float]:
    """(arrival s, ready s, energy Wh) of a flight-timed leg too short for the tables, with
    the flight model itself."""
    arrive, ready = leg_times_s(problem, length_m, speed_ms)
    return arrive, ready, leg_wh(problem, mass_kg, length_m, speed_ms, 0.0)


@jit_inline
def leg_step(
    sc: Screen, c: int, f: float, k: int, length: float, mass: float
) -> tuple[float, float, float]:
    """(arrival s, ready s, energy Wh) of a leg of ``length`` m at level ``k`` and mass
    ``mass`` (kg, in grid cell ``c`` at fraction ``f``), from the tables."""
    if sc.flight:
        if length >= sc.lmin_m[k]:
            dt = length * sc.inv_v[k]
            wh = lerp(sc.e0_wh, c, f, k) + lerp(sc.epm_wh, c, f, k) * length
            return dt + sc.arr_off_s[k], dt + sc.rdy_off_s[k], wh
        return short_leg(sc.problem, mass, length, sc.problem.levels_ms[k])
    dt = length * sc.inv_v[k]
    return dt, dt, lerp(sc.epm_wh, c, f, k) * length


@jit_inline
def fly_to(
    sc: Screen, prev: int, node: int, k: int, t: float, e: float, mass: float
) -> tuple[bool, float, float, float]:
    """Fly from node ``prev`` to waypoint node ``node`` at level ``k``, leaving at time ``t``
    (s) with ``e`` Wh used and ``mass`` kg on board, and stop there. Returns (late, the next
    departure's time s, energy Wh, mass kg)."""
    c, f = cell_of(mass, sc.m_lo, sc.inv_step)
    arrive, ready, wh = leg_step(sc, c, f, k, sc.dist_m[prev, node], mass)
    e = e + wh
    late = t + arrive > sc.deadline_s[node]
    after = mass - sc.payload_kg[node]
    s = sc.stop_s[node]
    if sc.flight:
        c2, f2 = cell_of(after, sc.m_lo, sc.inv_step)
        e = e + (sc.hov_wh[c2] + f2 * (sc.hov_wh[c2 + 1] - sc.hov_wh[c2])) * s
    elif s > 0:
        e = e + (sc.hov_wh[c] + f * (sc.hov_wh[c + 1] - sc.hov_wh[c])) * s
    return late, (t + ready) + sc.hold_s[node], e, after


@jit_inline
def fly_home(sc: Screen, prev: int, e: float, mass: float) -> float:
    """Energy (Wh) after the return from node ``prev`` with ``e`` Wh used and ``mass`` kg
    on board, at the level of least energy, and the landing; inf when no level is allowed."""
    c, f = cell_of(mass, sc.m_lo, sc.inv_step)
    length = sc.dist_m[prev, 0]
    if not sc.flight:
        k = sc.retc[c]
        if k < 0:
            return INF
        return e + lerp(sc.epm_wh, c, f, k) * length
    best = INF
    for k in range(sc.topc[c] + 1):
        best = min(best, leg_step(sc, c, f, k, length, mass)[2])
    hover = sc.hov_wh[c] + f * (sc.hov_wh[c + 1] - sc.hov_wh[c])
    return e + best + hover * sc.land_s


@jit_inline
def table_eval(
    sc: Screen,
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
    misses, mass kg) with the tables. Returns (misses among visited, energy Wh), or
    (BIG, inf) as soon as the misses pass ``miss_cap``, the energy the budget, or a leg is
    not flyable."""
    prev = 0 if lo == 0 else perm[lo - 1] + 1
    for pos in range(lo, nv):
        node = perm[pos] + 1
        c, _ = cell_of(mass, sc.m_lo, sc.inv_step)
        tk = sc.topc[c]
        if tk < 0:
            return BIG, INF
        late, t, e, mass = fly_to(sc, prev, node, min(nlv[node], tk), t, e, mass)
        if late:
            miss += 1
            if miss > miss_cap:
                return BIG, INF
        if e > sc.budget_wh:
            return BIG, INF
        prev = node
    e = fly_home(sc, prev, e, mass)
    if e > sc.budget_wh:
        return BIG, INF
    return miss, e


@jit
def table_prefix(
    sc: Screen,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    takeoff_kg: float,
    pre: Prefix,
) -> None:
    """Record into ``pre`` (time s, energy Wh, misses, mass kg) the state before each leg
    of ``perm[:nv]`` and after the last stop, as :func:`table_eval` computes it."""
    pt, pe, pm, pmass = pre
    t = sc.start_s
    e = sc.start_wh
    miss = 0
    mass = takeoff_kg
    prev = 0
    for pos in range(nv):
        pt[pos] = t
        pe[pos] = e
        pm[pos] = miss
        pmass[pos] = mass
        node = perm[pos] + 1
        c, _ = cell_of(mass, sc.m_lo, sc.inv_step)
        late, t, e, mass = fly_to(sc, prev, node, min(nlv[node], max(sc.topc[c], 0)), t, e, mass)
        if late:
            miss += 1
        prev = node
    pt[nv] = t
    pe[nv] = e
    pm[nv] = miss
    pmass[nv] = mass


@jit_inline
def score(
    sc: Screen,
    pre: Prefix,
    cand: NDArray[np.int64],
    cand_visited: int,
    nlv: NDArray[np.int64],
    lo: int,
    cap: int,
) -> tuple[int, float]:
    """Total misses (skipped ones included) and energy (Wh) of the candidate
    ``cand[:cand_visited]``, which flies the current solution's first ``lo`` legs; (BIG, inf)
    when it misses more than ``cap`` or breaks the budget."""
    n = cand.size
    pt, pe, pm, pmass = pre
    m, e = table_eval(
        sc, cand, cand_visited, nlv, lo, pt[lo], pe[lo], pm[lo], pmass[lo], cap - (n - cand_visited)
    )
    if m >= BIG:
        return BIG, INF
    return m + n - cand_visited, e


@jit
def full_score(
    sc: Screen,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    takeoff_kg: float,
) -> tuple[int, float]:
    """Total misses and energy (Wh) of ``perm[:nv]`` with the tables; (BIG, inf) when it
    breaks the budget or a leg is not flyable."""
    n = perm.size
    m, e = table_eval(sc, perm, nv, nlv, 0, sc.start_s, sc.start_wh, 0, takeoff_kg, BIG)
    if m >= BIG:
        return BIG, INF
    return m + n - nv, e


# ---------------------------------------------------------------------------------------
# The exact judgement.


@jit
def home_level(
    problem: KernelProblem, mass: float, length_m: float, row: NDArray[np.float64]
) -> int:
    """Level of the way home of ``length_m`` m at ``mass`` kg: the least energy per metre
    (cruise timing), or the least leg energy (flight timing) among the levels the mass
    allows; -1 if none is."""
    k = power_row(
        problem.power_kind,
        problem.power_params,
        mass,
        problem.levels_ms,
        problem.max_takeoff_kg,
        row,
        False,
    )
    if not problem.flight or k < 0:
        return k
    top = top_level(
        problem.power_kind, problem.power_params, mass, problem.levels_ms, problem.max_takeoff_kg
    )
    best_e = INF
    for q in range(top + 1):
        e = leg_wh(problem, mass, length_m, problem.levels_ms[q], 0.0)
        if e < best_e:
            best_e = e
            k = q
    return k


@jit
def exact_eval(
    problem: KernelProblem,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    used: NDArray[np.int64],
) -> tuple[int, float, bool]:
    """Fly ``perm[:nv]`` at the levels ``nlv`` (each clipped to the fastest the leg's mass
    allows) and home at :func:`home_level`, with the evaluator's arithmetic in its order of
    operations under the problem's timing; the levels flown go to ``used``. Returns (misses
    among visited, energy Wh, every leg flyable)."""
    levels_ms = problem.levels_ms
    row = np.empty(levels_ms.size)
    acc = np.zeros(TERMS)
    n_terms = mass_begin(acc, problem.takeoff_kg)
    mass = mass_value(acc, n_terms)
    t = problem.start_s
    e = problem.start_wh
    miss = 0
    prev = 0
    ok = True
    for pos in range(nv + 1):
        node = perm[pos] + 1 if pos < nv else 0
        length = problem.dist_m[prev, node]
        if node != 0:
            top = top_level(
                problem.power_kind, problem.power_params, mass, levels_ms, problem.max_takeoff_kg
            )
            k = min(nlv[node], max(top, 0))
        else:
            top = home_level(problem, mass, length, row)
            k = max(top, 0)
        ok = ok and top >= 0
        used[pos] = k
        v = levels_ms[k]
        arrive, ready = leg_times_s(problem, length, v)
        e = e + leg_wh(
            problem, mass, length, v, power_at(problem.power_kind, problem.power_params, mass, v)
        )
        if node != 0:
            if t + arrive > problem.deadline_s[node]:
                miss += 1
            n_terms = mass_add(acc, n_terms, -problem.payload_kg[node])
            after = mass_value(acc, n_terms)
            e = e + stop_wh(problem, node, mass, after)
            t = (t + ready) + hold_s(problem, node)
            mass = after
        else:
            e = e + landing_wh(problem, mass)
        prev = node
    return miss, e, ok
