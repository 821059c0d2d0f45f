"""The exact DP's bookkeeping: visited sets as bitmasks (ranks among the sets of one size),
each layer's tables (carried mass, way home, energy bound) and the trail of stored labels
from which the best plan is traced back."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import TERMS, set_mass
from uavplan.solvers._kernels.common import (
    INF,
    KernelProblem,
    out_of_time,
    power_row,
    top_level,
)
from uavplan.solvers._kernels.legs import flight_row

LayerTables = tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
]
"""Per visited set of a layer, by rank: carried mass (kg); under cruise timing the way
home's power (W) and speed (m/s), the energy bound's rate (J/m) and, per speed level (in
the fifth array, sets x levels), the power row (W; inf at a level the mass does not allow
or that a faster one dominates, :func:`~.common.power_row`); under flight timing the hover
power (W, in the second array) and, per speed level (two arrays of sets x levels), a ramp's
energy (J; inf at a level the mass does not allow) and the power (W) at the flown speed
(:func:`~.legs.flight_row`). The sixth array holds one unused row under cruise timing."""


@jit
def trail_back(
    par: NDArray[np.int32],
    lvl: NDArray[np.int8],
    node: NDArray[np.int8],
    g: int,
    order: NDArray[np.int64],
    lvls: NDArray[np.int64],
) -> int:
    """Fill ``order`` and ``lvls`` with the waypoints and leg levels that led to trail entry
    ``g`` (entry 0 is the start); returns how many waypoints."""
    nv = 0
    x = g
    while x > 0:
        nv += 1
        x = par[x]
    x = g
    for d in range(nv - 1, -1, -1):
        order[d] = node[x]
        lvls[d] = lvl[x]
        x = par[x]
    return nv


@jit
def binomials(n: int) -> NDArray[np.int64]:
    """Table ``c[a, b]`` = C(a, b) for 0 <= a, b <= n + 1 (0 when b > a)."""
    c = np.zeros((n + 2, n + 2), dtype=np.int64)
    for a in range(n + 2):
        c[a, 0] = 1
        for b in range(1, a + 1):
            c[a, b] = c[a - 1, b - 1] + c[a - 1, b]
    return c


@jit
def next_subset(s: int) -> int:
    """The next larger bitmask with as many bits set as ``s`` > 0 (Gosper's hack)."""
    low = s & -s
    r = s + low
    return (((r ^ s) >> 2) // low) | r


@jit
def subset_rank(s: int, binom: NDArray[np.int64]) -> int:
    """Position of bitmask ``s`` among the bitmasks with as many bits, in increasing order
    (its rank in the combinatorial number system)."""
    r = 0
    i = 1
    b = 0
    x = s
    while x:
        if x & 1:
            r += binom[b, i]
            i += 1
        x >>= 1
        b += 1
    return r


@jit
def cruise_set_tables(
    problem: KernelProblem,
    r: int,
    s: int,
    drops: int,
    have_pickups: bool,
    lb_epm_all: float,
    tables: LayerTables,
    row: NDArray[np.float64],
    acc: NDArray[np.float64],
) -> None:
    """Cruise timing: fill the power row (W per level, dominated levels inf), the way home
    (its power W and speed m/s, at the level of least energy per metre) and the energy
    bound's rate (J/m) of set ``s`` of rank ``r``; ``row`` and ``acc`` are scratch space."""
    mass, ret_p, ret_v, lb_epm, rows, _ = tables
    home_level = power_row(
        problem.power_kind,
        problem.power_params,
        mass[r],
        problem.levels_ms,
        problem.max_takeoff_kg,
        row,
        True,
    )
    for lv in range(row.size):
        rows[r, lv] = row[lv]
    ret_p[r] = row[home_level] if home_level >= 0 else INF
    ret_v[r] = problem.levels_ms[home_level] if home_level >= 0 else 1.0
    if have_pickups:
        bound_level = power_row(
            problem.power_kind,
            problem.power_params,
            set_mass(problem.takeoff_kg, problem.payload_kg, s | drops, acc),
            problem.levels_ms,
            problem.max_takeoff_kg,
            row,
            False,
        )
        lb_epm[r] = row[bound_level] / problem.levels_ms[bound_level] if bound_level >= 0 else 0.0
    else:
        lb_epm[r] = lb_epm_all


@jit
def flight_set_tables(problem: KernelProblem, r: int, tables: LayerTables) -> None:
    """Flight timing: fill the hover power (W, in ``ret_p``) at the carried mass of the set
    of rank ``r`` and the parts of its legs per level (:func:`~.legs.flight_row`), the
    ramps' energy inf at the levels its mass does not allow."""
    mass, ret_p, ret_v, _, ramp, peak = tables
    ret_p[r] = flight_row(problem, mass[r], ramp[r], peak[r])
    ret_v[r] = 1.0  # filled
    top = top_level(
        problem.power_kind,
        problem.power_params,
        mass[r],
        problem.levels_ms,
        problem.max_takeoff_kg,
    )
    for k in range(top + 1, problem.levels_ms.size):
        ramp[r, k] = INF


@jit
def new_layer_tables(problem: KernelProblem, count: int) -> LayerTables:
    """Room for the tables of ``count`` visited sets (:data:`LayerTables`)."""
    rows = count if problem.flight else 1
    nlev = problem.levels_ms.size
    return (
        np.empty(count),
        np.empty(count),
        np.empty(count),
        np.empty(count),
        np.empty((count, nlev)),
        np.empty((rows, nlev)),
    )


@jit
def layer_tables(
    problem: KernelProblem,
    k: int,
    count: int,
    tables: LayerTables,
    t0: float,
    time_limit: float,
) -> bool:
    """Fill the carried mass (kg) of each of the ``count`` visited sets of size ``k`` (by
    rank) in :data:`LayerTables` and mark the rest of each set's row as not yet filled (a
    way home speed of 0): :func:`fill_set_tables` fills it when a label reaches the set.
    Returns False if the time ran out."""
    acc = np.zeros(TERMS)
    mass, _, ret_v, _, _, _ = tables
    s = (1 << k) - 1
    for r in range(count):
        if (r & 127) == 127 and out_of_time(t0, time_limit):
            return False
        mass[r] = set_mass(problem.takeoff_kg, problem.payload_kg, s, acc)
        ret_v[r] = 0.0
        if r + 1 < count:
            s = next_subset(s)
    return True


@jit
def fill_set_tables(
    problem: KernelProblem,
    binom: NDArray[np.int64],
    sp: int,
    completion: tuple[int, bool, float],
    tables: LayerTables,
    row: NDArray[np.float64],
    acc: NDArray[np.float64],
) -> None:
    """Fill the :data:`LayerTables` rows not yet filled of the sets one waypoint larger than
    ``sp``: under cruise timing the way home's power (W) and speed (m/s) and the bound's
    rate (J/m) at the lightest mass any completion reaches (``completion`` = (the bitmask
    of the waypoints that drop a parcel, whether any picks one up, the rate when none
    does)); under flight timing the hover power and the legs' parts per level. ``row`` (one
    value per level) and ``acc`` (:data:`~uavplan.carried_mass.TERMS` values) are scratch
    space."""
    drops, have_pickups, lb_epm_all = completion
    n = problem.dist_m.shape[0] - 1
    for j in range(n):
        if (sp >> j) & 1:
            continue
        s = sp | (1 << j)
        r = subset_rank(s, binom)
        if tables[2][r] != 0.0:
            continue
        if problem.flight:
            flight_set_tables(problem, r, tables)
        else:
            cruise_set_tables(problem, r, s, drops, have_pickups, lb_epm_all, tables, row, acc)
