"""Helpers every kernel shares: the wall clock, the speed levels a mass allows, a row of
powers per level, the objective order and the time limit."""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import HAVE_NUMBA, jit
from uavplan.power.kernel import max_speed_at, power_at
from uavplan.tolerances import ENERGY_TIE_WH, MASS_TOL_KG, SPEED_TOL_MS

INF = np.inf
CHECK_EVERY = 2048
"""Units of work (labels or candidates handled) between two readings of the clock."""

if HAVE_NUMBA:  # pragma: no cover - depends on the environment
    from numba import objmode

    @jit
    def now() -> float:
        """Wall clock (s) readable inside compiled code."""
        with objmode(t="float64"):
            t = time.perf_counter()
        return t

else:  # pragma: no cover - depends on the environment

    def now() -> float:
        """Wall clock (s)."""
        return time.perf_counter()


# ---------------------------------------------------------------------------------------
# Small helpers.


@jit
def top_level(
    kind: int, p: NDArray[np.float64], mass: float, levels: NDArray[np.float64], mtom: float
) -> int:
    """Index of the fastest level allowed at ``mass`` (kg); -1 if none is."""
    if mass > mtom + MASS_TOL_KG:
        return -1
    vmax = max_speed_at(kind, p, mass)
    k = -1
    for i in range(levels.size):
        if levels[i] <= vmax + SPEED_TOL_MS:
            k = i
    return k


@jit
def power_row(
    kind: int,
    p: NDArray[np.float64],
    mass: float,
    levels: NDArray[np.float64],
    mtom: float,
    out: NDArray[np.float64],
    prune_dominated: bool,
) -> int:
    """Fill ``out[k]`` with the power (W) at each level (inf if not allowed; with
    ``prune_dominated`` also inf where a faster level costs no more energy per metre).

    Returns the index of the level of least energy per metre (-1 if none is allowed).
    """
    top = top_level(kind, p, mass, levels, mtom)
    best = -1
    best_epm = INF
    for k in range(levels.size - 1, -1, -1):
        if k > top:
            out[k] = INF
            continue
        pw = power_at(kind, p, mass, levels[k])
        epm = pw / levels[k]
        if prune_dominated and epm >= best_epm:
            out[k] = INF
        else:
            out[k] = pw
        if epm < best_epm:
            best_epm = epm
            best = k
    return best


@jit
def better(m1: int, s1: int, e1: float, m2: int, s2: int, e2: float) -> bool:
    """Whether objective (m1, s1, e1) is strictly better than (m2, s2, e2)."""
    if m1 != m2:
        return m1 < m2
    if s1 != s2:
        return s1 < s2
    return e1 < e2 - ENERGY_TIE_WH


@jit
def out_of_time(t0: float, time_limit: float) -> bool:
    """Whether more than ``time_limit`` s have passed since ``t0`` (never if the limit is 0
    or less)."""
    return time_limit > 0 and now() - t0 > time_limit
