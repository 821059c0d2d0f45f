"""The exact DP's bookkeeping: visited sets as bitmasks (ranks among the sets of one size),
each layer's tables (carried mass, way home, energy bound) and the trail of stored labels
from which the best plan is traced back."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import TERMS, set_mass
from uavplan.solvers._kernels.common import INF, KernelProblem, out_of_time, power_row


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
def layer_tables(
    problem: KernelProblem,
    k: int,
    count: int,
    drops: int,
    have_pickups: bool,
    lb_epm_all: float,
    mass: NDArray[np.float64],
    ret_p: NDArray[np.float64],
    ret_v: NDArray[np.float64],
    lb_epm: NDArray[np.float64],
    t0: float,
    time_limit: float,
) -> bool:
    """Fill, for each of the ``count`` visited sets of size ``k`` (by rank): the carried
    mass (kg), the power (W) and speed (m/s) of the least-energy way home, and the least
    energy per metre (J/m) at the lightest mass any completion can reach (every parcel of the
    bitmask ``drops`` dropped, no further pickup). Returns False if the time ran out."""
    power_kind = problem.power_kind
    power_params = problem.power_params
    payload_kg = problem.payload_kg
    levels_ms = problem.levels_ms
    max_takeoff_kg = problem.max_takeoff_kg
    takeoff_kg = problem.takeoff_kg
    row = np.empty(levels_ms.size)
    acc = np.zeros(TERMS)
    s = (1 << k) - 1
    for r in range(count):
        if (r & 127) == 127 and out_of_time(t0, time_limit):
            return False
        mass[r] = set_mass(takeoff_kg, payload_kg, s, acc)
        home_level = power_row(
            power_kind,
            power_params,
            mass[r],
            levels_ms,
            max_takeoff_kg,
            row,
            True,
        )
        ret_p[r] = row[home_level] if home_level >= 0 else INF
        ret_v[r] = levels_ms[home_level] if home_level >= 0 else 1.0
        if have_pickups:
            bound_level = power_row(
                power_kind,
                power_params,
                set_mass(takeoff_kg, payload_kg, s | drops, acc),
                levels_ms,
                max_takeoff_kg,
                row,
                False,
            )
            lb_epm[r] = row[bound_level] / levels_ms[bound_level] if bound_level >= 0 else 0.0
        else:
            lb_epm[r] = lb_epm_all
        if r + 1 < count:
            s = next_subset(s)
    return True
