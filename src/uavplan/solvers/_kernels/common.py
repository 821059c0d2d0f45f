"""Helpers every kernel shares: the wall clock, the speed levels a mass allows, a row of
powers per level, the objective order and the time limit."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, NamedTuple, TypeVar

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import HAVE_NUMBA, compiled, jit
from uavplan.power.kernel import PHYSICS, max_speed_at, power_at
from uavplan.power.physics import physics_power_row
from uavplan.tolerances import ENERGY_TIE_WH, MASS_TOL_KG, SPEED_TOL_MS


class KernelProblem(NamedTuple):
    """A problem flattened for the kernels (built by :func:`uavplan.solvers.base.arrays`);
    numba takes it as one argument. Node 0 is the depot, node ``i + 1`` waypoint ``i``.

    A start state needs no change to the kernels, which index ``dist_m[from, to]`` and start
    at node 0 at time 0: row 0 of ``dist_m`` holds the distances from the start position and
    column 0 those to the depot; ``deadline_s`` is shifted by the start time (a deadline
    already passed is negative, a certain miss); ``takeoff_kg`` includes the parcels carried
    at the start and ``budget_wh`` is the start's energy minus the reserve.
    """

    power_kind: int
    """Power model family (:mod:`uavplan.power.kernel`)."""
    power_params: NDArray[np.float64]
    """The power model's parameters."""
    dist_m: NDArray[np.float64]
    """Leg lengths (m), (n + 1) x (n + 1)."""
    payload_kg: NDArray[np.float64]
    """Parcel mass (kg) dropped per node (negative for a pickup; 0 at the depot)."""
    deadline_s: NDArray[np.float64]
    """Deadline (s after the start) per node."""
    service_s: NDArray[np.float64]
    """Service hover (s) per node."""
    levels_ms: NDArray[np.float64]
    """Speed levels (m/s), increasing."""
    max_takeoff_kg: float
    """Maximum take-off mass (kg)."""
    takeoff_kg: float
    """Mass (kg) at the start: the drone and every parcel on board."""
    budget_wh: float
    """Energy (Wh) the flight may use."""
    flight: bool
    """Whether legs and stops are timed and costed by the flight model (``flight`` timing;
    :mod:`uavplan.solvers._kernels.legs`), not by ``l / V`` (``cruise``)."""
    flight_params: NDArray[np.float64]
    """The flight model's packed parameters (:mod:`uavplan.flight.params`; zeros under cruise
    timing)."""
    hold_s: NDArray[np.float64]
    """Hold (s) per node between a stop's ``ready`` and the next departure: ``service_s``
    under cruise timing, the flight model's hover (at least the least hold) under flight."""
    start_s: float
    """Time (s) of the first departure: the take-off climb under flight timing, else 0."""
    start_wh: float
    """Energy (Wh) used before the first departure: the take-off climb under flight timing."""
    altitude_m: float
    """Cruise altitude (m) the landing descends from (flight timing)."""


F = TypeVar("F", bound=Callable[..., Any])


def jit_inline(func: F) -> F:
    """:func:`uavplan._jit.jit`, and inlined into its callers by numba: the candidate
    judgement, the annealing moves and the bounded exact kernel's per-state bounds run
    thousands to millions of times, and a call would pay for the reference counts of every
    array it is passed."""
    if not HAVE_NUMBA:
        return func
    return compiled(func, inline="always")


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
    power_kind: int,
    power_params: NDArray[np.float64],
    mass: float,
    levels_ms: NDArray[np.float64],
    max_takeoff_kg: float,
) -> int:
    """Index of the fastest level allowed at ``mass`` (kg); -1 if none is."""
    if mass > max_takeoff_kg + MASS_TOL_KG:
        return -1
    vmax = max_speed_at(power_kind, power_params, mass)
    k = -1
    for i in range(levels_ms.size):
        if levels_ms[i] <= vmax + SPEED_TOL_MS:
            k = i
    return k


@jit
def power_row(
    power_kind: int,
    power_params: NDArray[np.float64],
    mass: float,
    levels_ms: NDArray[np.float64],
    max_takeoff_kg: float,
    out: NDArray[np.float64],
    prune_dominated: bool,
) -> int:
    """Fill ``out[k]`` with the power (W) at each level (inf if not allowed; with
    ``prune_dominated`` also inf where a faster level costs no more energy per metre).

    Returns the index of the level of least energy per metre (-1 if none is allowed).
    """
    top = top_level(power_kind, power_params, mass, levels_ms, max_takeoff_kg)
    rowwise = power_kind == PHYSICS and top >= 0
    if rowwise:  # the same bits as power_at, every level at once
        physics_power_row(power_params, mass, levels_ms, top + 1, out)
    best = -1
    best_epm = INF
    for k in range(levels_ms.size - 1, -1, -1):
        if k > top:
            out[k] = INF
            continue
        pw = out[k] if rowwise else power_at(power_kind, power_params, mass, levels_ms[k])
        epm = pw / levels_ms[k]
        if prune_dominated and epm >= best_epm:
            out[k] = INF
        else:
            out[k] = pw
        if epm < best_epm:
            best_epm = epm
            best = k
    return best


@jit
def power_grid(
    power_kind: int,
    power_params: NDArray[np.float64],
    mass_kg: NDArray[np.float64],
    speed_ms: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    """``out[g, k]``: the power (W) at each mass (kg) and speed (m/s), the same bits as
    ``power_at`` (for the physics family a row per mass,
    :func:`~uavplan.power.physics.physics_power_row`). No speed is checked against what the
    mass allows."""
    for g in range(mass_kg.size):
        if power_kind == PHYSICS:
            physics_power_row(power_params, mass_kg[g], speed_ms, speed_ms.size, out[g])
            continue
        for k in range(speed_ms.size):
            out[g, k] = power_at(power_kind, power_params, mass_kg[g], speed_ms[k])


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
