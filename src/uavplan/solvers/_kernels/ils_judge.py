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
from uavplan.solvers._kernels.ils_tables import (
    BIG,
    SHORT_LENGTHS,
    SHORT_MASSES,
    Prefix,
    Screen,
    cell_of,
    is_flight,
)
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
def flight_leg(
    levels: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    short: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    mass_grid: tuple[float, float],
    cell: tuple[int, float],
    e0: NDArray[np.float64],
    k: int,
    length: float,
    mass: float,
) -> tuple[float, float, float]:
    """Under flight timing, (arrival s, ready s, energy Wh but the slope's part) of a leg
    of ``length`` m at level ``k``: from the long-leg offsets ``levels`` (arrival, ready,
    shortest long leg) and intercepts ``e0`` in grid ``cell``, or from the short-leg tables
    ``short`` (times, energies, grid lengths per metre; ``mass_grid``: lightest mass and
    grid masses per kg). A long leg's caller adds ``l / v_f`` and the slope's energy."""
    arr_off, rdy_off, lmin = levels
    if length >= lmin[k]:
        c, f = cell
        return arr_off[k], rdy_off[k], e0[c, k] + f * (e0[c + 1, k] - e0[c, k])
    st, sw, per_m = short
    u = max(length, 0.0) * per_m[k]  # no division: its zero check slows the loop down
    i = min(int(u), SHORT_LENGTHS - 2)
    g = u - i
    w = min(max((mass - mass_grid[0]) * mass_grid[1], 0.0), SHORT_MASSES - 1.0)
    j = min(int(w), SHORT_MASSES - 2)
    h = w - j
    lo = sw[k, j, i] + g * (sw[k, j, i + 1] - sw[k, j, i])
    hi = sw[k, j + 1, i] + g * (sw[k, j + 1, i + 1] - sw[k, j + 1, i])
    arrive = st[k, i, 0] + g * (st[k, i + 1, 0] - st[k, i, 0])
    return arrive, st[k, i, 1] + g * (st[k, i + 1, 1] - st[k, i, 1]), lo + h * (hi - lo)


@jit_inline
def flight_walk(
    sc: Screen,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    lo: int,
    state: tuple[float, float, int, float],
    miss_cap: int,
    pre: Prefix,
    record: bool,
) -> tuple[int, float]:
    """:func:`table_eval` (or with ``record`` :func:`table_prefix`, which flies every leg
    and not home) under flight timing: each leg's time and energy from the long-leg
    offsets and intercepts or the short-leg tables, the hold at the mass after the release,
    the way home at the level of least energy and the landing."""
    t, e, miss, mass = state
    dist_m, payload_kg, deadline_s, hold, stop_s = (
        sc.dist_m, sc.payload_kg, sc.deadline_s, sc.hold_s, sc.stop_s
    )  # fmt: skip
    inv_v, epm, e0, hov, topc = sc.inv_v, sc.epm_wh, sc.e0_wh, sc.hov_wh, sc.topc
    m_lo, inv_step, budget, land_s = sc.m_lo, sc.inv_step, sc.budget_wh, sc.land_s
    levels = (sc.arr_off_s, sc.rdy_off_s, sc.lmin_m)
    short = (sc.short_s, sc.short_wh, sc.short_per_m)
    mass_grid = (m_lo, sc.short_inv_step)
    prev = 0 if lo == 0 else perm[lo - 1] + 1
    for pos in range(lo, nv):
        if record:
            pre[0][pos], pre[1][pos], pre[2][pos], pre[3][pos] = t, e, miss, mass
        node = perm[pos] + 1
        c, f = cell_of(mass, m_lo, inv_step)
        if topc[c] < 0 and not record:
            return BIG, INF
        k = min(nlv[node], max(topc[c], 0))
        length = dist_m[prev, node]
        arrive, ready, wh = flight_leg(levels, short, mass_grid, (c, f), e0, k, length, mass)
        if length >= levels[2][k]:
            dt = length * inv_v[k]
            arrive, ready = arrive + dt, ready + dt
            wh = wh + (epm[c, k] + f * (epm[c + 1, k] - epm[c, k])) * length
        e = e + wh
        if t + arrive > deadline_s[node]:
            miss += 1
            if miss > miss_cap and not record:
                return BIG, INF
        c, f = cell_of(mass - payload_kg[node], m_lo, inv_step)
        e = e + (hov[c] + f * (hov[c + 1] - hov[c])) * stop_s[node]
        t = (t + ready) + hold[node]
        if e > budget and not record:
            return BIG, INF
        mass = mass - payload_kg[node]
        prev = node
    if record:
        pre[0][nv], pre[1][nv], pre[2][nv], pre[3][nv] = t, e, miss, mass
        return miss, e
    c, f = cell_of(mass, m_lo, inv_step)
    length = dist_m[prev, 0]
    best = INF
    for q in range(topc[c] + 1):  # the least energy over the levels allowed
        _, _, wh = flight_leg(levels, short, mass_grid, (c, f), e0, q, length, mass)
        if length >= levels[2][q]:
            wh = wh + (epm[c, q] + f * (epm[c + 1, q] - epm[c, q])) * length
        best = min(best, wh)
    e = e + best + (hov[c] + f * (hov[c + 1] - hov[c])) * land_s
    if e > budget:
        return BIG, INF
    return miss, e


@jit_inline
def table_eval(
    sc: Screen,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    lo: int,
    state: tuple[float, float, int, float],
    miss_cap: int,
    pre: Prefix,
) -> tuple[int, float]:
    """Fly ``perm[lo:nv]`` and home from ``state`` (time s, energy Wh, misses, mass kg)
    before leg ``lo`` with the tables. Returns (misses among visited, energy Wh), or
    (BIG, inf) as soon as the misses pass ``miss_cap``, the energy the budget, or a leg is
    not flyable; ``pre`` is not written. Under cruise timing the loop is the search's
    innermost and kept lean (the flight terms, even skipped, slow it): flight timing is
    :func:`flight_walk`, and the prefix :func:`table_prefix` has a loop of its own."""
    if is_flight(sc):
        return flight_walk(sc, perm, nv, nlv, lo, state, miss_cap, pre, False)
    t, e, miss, mass = state
    dist_m, payload_kg, deadline_s, service_s = sc.dist_m, sc.payload_kg, sc.deadline_s, sc.stop_s
    inv_v, epm, hov, topc, retc = sc.inv_v, sc.epm_wh, sc.hov_wh, sc.topc, sc.retc
    m_lo, inv_step, budget = sc.m_lo, sc.inv_step, sc.budget_wh
    prev = 0 if lo == 0 else perm[lo - 1] + 1
    for pos in range(lo, nv):
        node = perm[pos] + 1
        c, f = cell_of(mass, m_lo, inv_step)
        tk = topc[c]
        if tk < 0:
            return BIG, INF
        k = min(nlv[node], tk)
        length = dist_m[prev, node]
        t = t + length * inv_v[k]
        e = e + (epm[c, k] + f * (epm[c + 1, k] - epm[c, k])) * length
        if t > deadline_s[node]:
            miss += 1
            if miss > miss_cap:
                return BIG, INF
        s = service_s[node]
        if s > 0:
            e = e + (hov[c] + f * (hov[c + 1] - hov[c])) * s
            t = t + s
        if e > budget:
            return BIG, INF
        mass = mass - payload_kg[node]
        prev = node
    c, f = cell_of(mass, m_lo, inv_step)
    k = retc[c]
    if k < 0:
        return BIG, INF
    e = e + (epm[c, k] + f * (epm[c + 1, k] - epm[c, k])) * dist_m[prev, 0]
    if e > budget:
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
    if is_flight(sc):
        state = (sc.start_s, sc.start_wh, 0, takeoff_kg)
        flight_walk(sc, perm, nv, nlv, 0, state, BIG, pre, True)
        return
    pt, pe, pm, pmass = pre
    t = e = 0.0
    miss = 0
    mass = takeoff_kg
    prev = 0
    for pos in range(nv):
        pt[pos], pe[pos], pm[pos], pmass[pos] = t, e, miss, mass
        node = perm[pos] + 1
        c, f = cell_of(mass, sc.m_lo, sc.inv_step)
        k = min(nlv[node], max(sc.topc[c], 0))
        length = sc.dist_m[prev, node]
        t = t + length * sc.inv_v[k]
        e = e + (sc.epm_wh[c, k] + f * (sc.epm_wh[c + 1, k] - sc.epm_wh[c, k])) * length
        if t > sc.deadline_s[node]:
            miss += 1
        s = sc.stop_s[node]
        if s > 0:
            e = e + (sc.hov_wh[c] + f * (sc.hov_wh[c + 1] - sc.hov_wh[c])) * s
            t = t + s
        mass = mass - sc.payload_kg[node]
        prev = node
    pt[nv], pe[nv], pm[nv], pmass[nv] = t, e, miss, mass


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
    state = (pt[lo], pe[lo], pm[lo], pmass[lo])
    m, e = table_eval(sc, cand, cand_visited, nlv, lo, state, cap - (n - cand_visited), pre)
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
    pre = (np.empty(0), np.empty(0), np.empty(0, dtype=np.int64), np.empty(0))
    state = (sc.start_s, sc.start_wh, 0, takeoff_kg)
    m, e = table_eval(sc, perm, nv, nlv, 0, state, BIG, pre)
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
