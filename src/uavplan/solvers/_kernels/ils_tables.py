"""Iterated local search, part 1: the random stream, the power tables over the carried mass
and the candidate judgement (see :mod:`uavplan.solvers._kernels.ils`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import TERMS, mass_add, mass_begin, mass_value
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels.common import INF, KernelProblem, jit_inline, power_row, top_level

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
"""What :func:`table_eval` judges with: distances (m), payloads (kg), deadlines (s), service
times (s), 1 / levels (s/m); energy per metre (Wh/m, grid x level), hover energy per second
(Wh/s), fastest and least-energy level per cell; budget (Wh), lightest mass (kg), grid points
per kg."""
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
    power_kind: int,
    power_params: NDArray[np.float64],
    levels_ms: NDArray[np.float64],
    max_takeoff_kg: float,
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
    nlev = levels_ms.size
    epm = np.empty((GRID, nlev))
    hov = np.empty(GRID)
    top = np.empty(GRID, dtype=np.int64)
    row = np.empty(nlev)
    step = (m_hi - m_lo) / (GRID - 1)
    for g in range(GRID):
        m = m_lo + g * step
        top[g] = top_level(power_kind, power_params, m, levels_ms, max_takeoff_kg)
        for k in range(nlev):
            if k <= top[g]:
                epm[g, k] = (
                    power_at(power_kind, power_params, m, levels_ms[k]) / levels_ms[k] / 3600.0
                )
            else:
                epm[g, k] = INF
        hov[g] = power_at(power_kind, power_params, m, 0.0) / 3600.0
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
        power_row(
            power_kind,
            power_params,
            m_lo + c * step,
            levels_ms,
            max_takeoff_kg,
            row,
            True,
        )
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
    (
        dist_m,
        payload_kg,
        deadline_s,
        service_s,
        inv_v,
        epm,
        hov,
        topc,
        retc,
        budget_wh,
        m_lo,
        inv_step,
    ) = tb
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
        if e > budget_wh:
            return BIG, INF
        mass = mass - payload_kg[node]
        prev = node
    c, f = cell_of(mass, m_lo, inv_step)
    k = retc[c]
    if k < 0:
        return BIG, INF
    e = e + (epm[c, k] + f * (epm[c + 1, k] - epm[c, k])) * dist_m[prev, 0]
    if e > budget_wh:
        return BIG, INF
    return miss, e


@jit
def table_prefix(
    tb: Tables,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    takeoff_kg: float,
    pre: Prefix,
) -> None:
    """Record into ``pre`` (time s, energy Wh, misses, mass kg) the state before each leg
    of ``perm[:nv]`` and after the last stop, as :func:`table_eval` computes it."""
    (
        dist_m,
        payload_kg,
        deadline_s,
        service_s,
        inv_v,
        epm,
        hov,
        topc,
        _,
        _,
        m_lo,
        inv_step,
    ) = tb
    pt, pe, pm, pmass = pre
    t = 0.0
    e = 0.0
    miss = 0
    mass = takeoff_kg
    prev = 0
    for pos in range(nv):
        pt[pos] = t
        pe[pos] = e
        pm[pos] = miss
        pmass[pos] = mass
        node = perm[pos] + 1
        c, f = cell_of(mass, m_lo, inv_step)
        k = min(nlv[node], max(topc[c], 0))
        length = dist_m[prev, node]
        t = t + length * inv_v[k]
        e = e + (epm[c, k] + f * (epm[c + 1, k] - epm[c, k])) * length
        if t > deadline_s[node]:
            miss += 1
        s = service_s[node]
        if s > 0:
            e = e + (hov[c] + f * (hov[c + 1] - hov[c])) * s
            t = t + s
        mass = mass - payload_kg[node]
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
        tb, cand, cand_visited, nlv, lo, pt[lo], pe[lo], pm[lo], pmass[lo], cap - (n - cand_visited)
    )
    if m >= BIG:
        return BIG, INF
    return m + n - cand_visited, e


@jit
def full_score(
    tb: Tables,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    takeoff_kg: float,
) -> tuple[int, float]:
    """Total misses and energy (Wh) of ``perm[:nv]`` with the tables; (BIG, inf) when it
    breaks the budget or a leg is not flyable."""
    n = perm.size
    m, e = table_eval(tb, perm, nv, nlv, 0, 0.0, 0.0, 0, takeoff_kg, BIG)
    if m >= BIG:
        return BIG, INF
    return m + n - nv, e


@jit
def exact_eval(
    problem: KernelProblem,
    perm: NDArray[np.int64],
    nv: int,
    nlv: NDArray[np.int64],
    used: NDArray[np.int64],
) -> tuple[int, float, bool]:
    """Fly ``perm[:nv]`` at the levels ``nlv`` (each clipped to the fastest the leg's mass
    allows) and home at the level of least energy, with the exact power formulas in the
    evaluator's order of operations; the levels flown go to ``used``. Returns (misses
    among visited, energy Wh, every leg flyable)."""
    power_kind = problem.power_kind
    power_params = problem.power_params
    dist_m = problem.dist_m
    payload_kg = problem.payload_kg
    deadline_s = problem.deadline_s
    service_s = problem.service_s
    levels_ms = problem.levels_ms
    max_takeoff_kg = problem.max_takeoff_kg
    takeoff_kg = problem.takeoff_kg
    row = np.empty(levels_ms.size)
    acc = np.zeros(TERMS)
    n_terms = mass_begin(acc, takeoff_kg)
    mass = mass_value(acc, n_terms)
    t = 0.0
    e = 0.0
    miss = 0
    prev = 0
    ok = True
    for pos in range(nv + 1):
        node = perm[pos] + 1 if pos < nv else 0
        if node != 0:
            top = top_level(
                power_kind,
                power_params,
                mass,
                levels_ms,
                max_takeoff_kg,
            )
            if top < 0:
                ok = False
                top = 0
            k = min(nlv[node], top)
        else:
            k = power_row(
                power_kind,
                power_params,
                mass,
                levels_ms,
                max_takeoff_kg,
                row,
                False,
            )
            if k < 0:
                ok = False
                k = 0
        used[pos] = k
        v = levels_ms[k]
        length = dist_m[prev, node]
        pw = power_at(power_kind, power_params, mass, v)
        t = t + length / v
        e = e + pw * length / v / 3600.0
        if node != 0:
            if t > deadline_s[node]:
                miss += 1
            if service_s[node] > 0:
                e = e + power_at(power_kind, power_params, mass, 0.0) * service_s[node] / 3600.0
            t = t + service_s[node]
            n_terms = mass_add(acc, n_terms, -payload_kg[node])
            mass = mass_value(acc, n_terms)
        prev = node
    return miss, e, ok


# ---------------------------------------------------------------------------------------
# Moves: each writes the candidate into ``out`` and returns (visited count, first leg that
# changed).
