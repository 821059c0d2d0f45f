"""The Pareto label pool shared by the label-setting kernels (speeds, brute, exact), and the
legs a label is extended by, timed and costed under the problem's timing
(:mod:`uavplan.solvers._kernels.legs`)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.solvers._kernels.common import (
    INF,
    KernelProblem,
    jit_inline,
    power_row,
)
from uavplan.solvers._kernels.legs import flight_row, landing_wh, leg_times_s, leg_wh_cached
from uavplan.tolerances import ENERGY_TOL_WH

M, T, E, PAR, LVL, NODE = 0, 1, 2, 3, 4, 5
NCOL = 6


@jit
def new_pool(cap: int) -> NDArray[np.float64]:
    """A label array with room for ``cap`` rows; row 0 is the start at the depot."""
    pool = np.zeros((max(cap, 1), NCOL))
    pool[0, PAR] = -1.0
    pool[0, NODE] = -1.0
    return pool


@jit
def grow(pool: NDArray[np.float64], used: int, need: int) -> NDArray[np.float64]:
    """``pool`` with room for ``need`` more rows after ``used`` (grown by half when full)."""
    cap = pool.shape[0]
    if used + need <= cap:
        return pool
    while used + need > cap:
        cap += cap // 2 + 1
    out = np.empty((cap, pool.shape[1]))
    out[:used] = pool[:used]
    return out


@jit
def extend(
    pool: NDArray[np.float64],
    a0: int,
    a1: int,
    row: NDArray[np.float64],
    levels_ms: NDArray[np.float64],
    length: float,
    deadline: float,
    service: float,
    hover_w: float,
    lb_home_wh: float,
    budget_wh: float,
    cand: NDArray[np.float64],
    nc: int,
) -> int:
    """Append to ``cand`` (from row ``nc``) every label ``pool[a0:a1]`` extended by one leg of
    ``length`` m at each level with finite power ``row[k]`` (W), arriving against
    ``deadline`` (s), hovering ``service`` s at ``hover_w`` W. Candidates whose energy plus
    ``lb_home_wh`` exceeds the budget are dropped. ``cand`` must have room. Returns the new
    candidate count."""
    return extend_cols(
        pool[:, T],
        pool[:, E],
        pool[:, M],
        a0,
        a1,
        row,
        levels_ms,
        length,
        deadline,
        service,
        hover_w,
        lb_home_wh,
        budget_wh,
        cand,
        nc,
    )


@jit
def extend_cols(
    ts: NDArray[np.float64],
    es: NDArray[np.float64],
    ms: NDArray[Any],
    a0: int,
    a1: int,
    row: NDArray[np.float64],
    levels_ms: NDArray[np.float64],
    length: float,
    deadline: float,
    service: float,
    hover_w: float,
    lb_home_wh: float,
    budget_wh: float,
    cand: NDArray[np.float64],
    nc: int,
) -> int:
    """:func:`extend` for labels held as columns: times ``ts`` (s), energies ``es`` (Wh) and
    misses ``ms`` (any number type)."""
    for a in range(a0, a1):
        for k in range(levels_ms.size):
            pw = row[k]
            if pw == INF:
                continue
            v = levels_ms[k]
            t2 = ts[a] + length / v
            e2 = es[a] + pw * length / v / 3600.0
            m2 = float(ms[a])
            if t2 > deadline:
                m2 += 1.0
            if service > 0:
                e2 = e2 + hover_w * service / 3600.0
            t2 = t2 + service
            if e2 + lb_home_wh > budget_wh + ENERGY_TOL_WH:
                continue
            cand[nc, M] = m2
            cand[nc, T] = t2
            cand[nc, E] = e2
            cand[nc, PAR] = a
            cand[nc, LVL] = k
            nc += 1
    return nc


SMALL_SORT = 48
"""Up to this many candidates :func:`pareto_keep` sorts by insertion (no allocation of a
merge sort's buffers), above it by a stable merge sort on time then insertion within ties:
the same order either way."""


@jit_inline
def sort_labels(cand: NDArray[np.float64], nc: int, order: NDArray[np.int64]) -> None:
    """Fill ``order[:nc]`` with the rows of ``cand[:nc]`` in a stable order by (time,
    energy, misses)."""
    if nc <= SMALL_SORT:
        for a in range(nc):
            order[a] = a
        i = 0
        j = nc
    else:
        order[:nc] = np.argsort(cand[:nc, T], kind="mergesort")
        i = 0
        j = 0
    while i < nc:
        if nc > SMALL_SORT:  # the run of equal times from i
            j = i + 1
            while j < nc and cand[order[j], T] == cand[order[i], T]:
                j += 1
        for a in range(i + 1, j):
            x = order[a]
            tx, ex, mx = cand[x, T], cand[x, E], cand[x, M]
            b = a - 1
            while b >= i:
                y = order[b]
                ty, ey = cand[y, T], cand[y, E]
                if ty < tx or (ty == tx and (ey < ex or (ey == ex and cand[y, M] <= mx))):
                    break
                order[b + 1] = y
                b -= 1
            order[b + 1] = x
        i = j


@jit_inline
def pareto_front(
    cand: NDArray[np.float64],
    nc: int,
    n_miss: int,
    order: NDArray[np.int64],
    least: NDArray[np.float64],
    keep: NDArray[np.int64],
) -> int:
    """:func:`pareto_keep` into scratch space: ``order`` and ``keep`` with room for ``nc``
    rows, ``least`` for ``n_miss + 2``; fills ``keep[:count]`` and returns the count."""
    sort_labels(cand, nc, order)
    least[: n_miss + 2] = INF  # least energy kept with at most q misses, per q
    nk = 0
    for a in range(nc):
        x = order[a]
        m = int(cand[x, M])
        e = cand[x, E]
        if least[min(m, n_miss + 1)] <= e:
            continue
        keep[nk] = x
        nk += 1
        for q in range(m, n_miss + 2):
            least[q] = min(least[q], e)
    return nk


@jit
def pareto_keep(cand: NDArray[np.float64], nc: int, n_miss: int) -> NDArray[np.int64]:
    """Rows of the non-dominated labels among ``cand[:nc]`` by (misses, time, energy)."""
    order = np.empty(nc, dtype=np.int64)
    keep = np.empty(nc, dtype=np.int64)
    nk = pareto_front(cand, nc, n_miss, order, np.empty(n_miss + 2), keep)
    return keep[:nk]


@jit
def store(
    pool: NDArray[np.float64],
    used: int,
    cand: NDArray[np.float64],
    keep: NDArray[np.int64],
    node: int,
) -> tuple[NDArray[np.float64], int]:
    """Append the candidate rows ``keep`` to the pool as labels at waypoint ``node``."""
    pool = grow(pool, used, keep.size)
    for x in keep:
        for c in range(NODE):
            pool[used, c] = cand[x, c]
        pool[used, NODE] = node
        used += 1
    return pool, used


@jit
def trace_back(
    pool: NDArray[np.float64], a: int, order: NDArray[np.int64], lvl: NDArray[np.int64]
) -> int:
    """Fill ``order`` and ``lvl`` with the waypoints and leg levels that led to label ``a``;
    returns how many waypoints."""
    nv = 0
    x = a
    while x > 0:
        nv += 1
        x = int(pool[x, PAR])
    x = a
    for d in range(nv - 1, -1, -1):
        order[d] = int(pool[x, NODE])
        lvl[d] = int(pool[x, LVL])
        x = int(pool[x, PAR])
    return nv


@jit
def home_bound_wh(
    power_kind: int,
    power_params: NDArray[np.float64],
    mass_kg: float,
    levels_ms: NDArray[np.float64],
    max_takeoff_kg: float,
    length: float,
    row: NDArray[np.float64],
) -> tuple[float, int]:
    """Least energy (Wh) to fly ``length`` m at ``mass_kg`` over the allowed levels, and
    that level (inf and -1 if none is allowed)."""
    home_level = power_row(power_kind, power_params, mass_kg, levels_ms, max_takeoff_kg, row, False)
    if home_level < 0:
        return INF, -1
    return row[home_level] * length / levels_ms[home_level] / 3600.0, home_level


# ---------------------------------------------------------------------------------------
# Legs under the problem's timing, per speed level.


@jit
def leg_times(problem: KernelProblem) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per leg ``(i, j)`` between nodes and speed level ``k``: the arrival and ready times
    (s after the departure; :func:`~.legs.leg_times_s`), each (n + 1, n + 1, levels)."""
    size = problem.dist_m.shape[0]
    nlev = problem.levels_ms.size
    arrive = np.empty((size, size, nlev))
    ready = np.empty((size, size, nlev))
    for i in range(size):
        for j in range(size):
            for k in range(nlev):
                a, r = leg_times_s(problem, problem.dist_m[i, j], problem.levels_ms[k])
                arrive[i, j, k] = a
                ready[i, j, k] = r
    return arrive, ready


@jit_inline
def leg_row(
    problem: KernelProblem,
    mass_kg: float,
    length_m: float,
    row: NDArray[np.float64],
    hover_w: float,
    ramp_j: NDArray[np.float64],
    peak_power_w: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    """Fill ``out[k]`` with the energy (Wh) of a leg of ``length_m`` at ``mass_kg`` at each
    level ``k`` whose power ``row[k]`` (W) is finite (inf elsewhere), with the parts of
    :func:`~.legs.flight_row` at that mass (unused under cruise timing)."""
    for k in range(row.size):
        if row[k] == INF:
            out[k] = INF
        else:
            out[k] = leg_wh_cached(
                problem, mass_kg, length_m, k, row[k], hover_w, ramp_j, peak_power_w
            )


@jit_inline
def cheapest_leg(
    problem: KernelProblem,
    mass_kg: float,
    length_m: float,
    row: NDArray[np.float64],
    hover_w: float,
    ramp_j: NDArray[np.float64],
    peak_power_w: NDArray[np.float64],
) -> tuple[float, int]:
    """Least energy (Wh) of a leg of ``length_m`` at ``mass_kg`` over the levels whose
    ``row[k]`` is finite, and the lowest level that gives it (inf and -1 if none)."""
    best = INF
    level = -1
    for k in range(row.size):
        if row[k] == INF:
            continue
        e = leg_wh_cached(problem, mass_kg, length_m, k, row[k], hover_w, ramp_j, peak_power_w)
        if e < best:
            best = e
            level = k
    return best, level


@jit
def extend_legs(
    pool: NDArray[np.float64],
    col_t: int,
    col_e: int,
    ms: NDArray[Any],
    a0: int,
    a1: int,
    arrive_s: NDArray[np.float64],
    ready_s: NDArray[np.float64],
    leg: tuple[int, int],
    leg_e: NDArray[np.float64],
    stop: tuple[float, float, float],
    lb_home_wh: float,
    budget_wh: float,
    cand: NDArray[np.float64],
    nc: int,
) -> int:
    """Append to ``cand`` (from row ``nc``) every label ``a0 <= a < a1`` (times
    ``pool[a, col_t]`` s, energies ``pool[a, col_e]`` Wh, misses ``ms[a]``) extended by the
    leg ``leg`` = (from node, to node) at each level ``k`` of finite energy ``leg_e[k]``
    (Wh), arriving ``arrive_s[from, to, k]`` s after the departure and ready
    ``ready_s[from, to, k]`` s after it (:func:`leg_times`); ``stop`` = (deadline s, the
    stop's energy Wh, its hold s): the evaluator's arithmetic in its order. Candidates whose
    energy plus ``lb_home_wh`` exceeds the budget are dropped. ``cand`` must have room.
    Returns the new candidate count."""
    i, j = leg
    deadline, stop_e, hold = stop
    for a in range(a0, a1):
        t = pool[a, col_t]
        e = pool[a, col_e]
        m = float(ms[a])
        for k in range(leg_e.size):
            ek = leg_e[k]
            if ek == INF:
                continue
            e2 = (e + ek) + stop_e
            if e2 + lb_home_wh > budget_wh + ENERGY_TOL_WH:
                continue
            cand[nc, M] = m + 1.0 if t + arrive_s[i, j, k] > deadline else m
            cand[nc, T] = (t + ready_s[i, j, k]) + hold
            cand[nc, E] = e2
            cand[nc, PAR] = a
            cand[nc, LVL] = k
            nc += 1
    return nc


@jit
def fly_nowhere(problem: KernelProblem, row: NDArray[np.float64]) -> tuple[float, int]:
    """Energy (Wh) and level of the plan that visits nothing (the flight from the start
    straight home): 0 Wh under cruise timing (as the kernels count it; the level of least
    energy per metre), under flight timing the take-off, the cheapest leg home and the
    landing, in the evaluator's order. ``row`` is scratch space."""
    m0 = problem.takeoff_kg
    level = power_row(
        problem.power_kind,
        problem.power_params,
        m0,
        problem.levels_ms,
        problem.max_takeoff_kg,
        row,
        False,
    )
    if not problem.flight:
        return 0.0, max(level, 0)
    nlev = problem.levels_ms.size
    ramp = np.empty(nlev)
    peak = np.empty(nlev)
    hover = flight_row(problem, m0, ramp, peak)
    e, level = cheapest_leg(problem, m0, problem.dist_m[0, 0], row, hover, ramp, peak)
    return (problem.start_wh + e) + landing_wh(problem, m0), max(level, 0)
