"""The exact DP's bounds: the fewest further misses and the least energy any completion
of a label can have, under either timing (see :mod:`uavplan.solvers.exact` for why each
is a bound)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import TERMS, set_mass
from uavplan.solvers._kernels.common import (
    INF,
    KernelProblem,
    power_row,
)
from uavplan.solvers._kernels.labels import (
    cheapest_leg,
    leg_times,
)
from uavplan.solvers._kernels.legs import flight_row, landing_wh, leg_parts

BOUND_SLACK = 1e-9
"""Relative (energy) and absolute (s) amount the flight-timing bounds are lowered by, so
that a sum rounded in another order never cuts a plan the evaluator accepts."""

Bounds = tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
]
"""Per run: the legs' arrival and ready times per level (s, (n + 1) x (n + 1) x levels;
:func:`~.labels.leg_times`), the soonest arrival (s, :func:`soonest_arrival_s`), the
flight-timing energy bound home per node (Wh, :func:`flight_home_bound_wh`) and the legs'
mass-free energy parts (:func:`~.legs.leg_parts`)."""


@jit
def completion_bound(problem: KernelProblem) -> tuple[int, bool, float]:
    """The bitmask of the waypoints that drop a parcel, whether any picks one up, and the
    least energy per metre (J/m) at the lightest mass any flight can reach (every parcel
    dropped, no pickup): the energy bound's rate when there are no pickups."""
    power_kind = problem.power_kind
    power_params = problem.power_params
    dist_m = problem.dist_m
    payload_kg = problem.payload_kg
    levels_ms = problem.levels_ms
    max_takeoff_kg = problem.max_takeoff_kg
    takeoff_kg = problem.takeoff_kg
    n = dist_m.shape[0] - 1
    drops = 0
    have_pickups = False
    for j in range(1, n + 1):
        if payload_kg[j] > 0:
            drops |= 1 << (j - 1)
        if payload_kg[j] < 0:
            have_pickups = True
    row = np.empty(levels_ms.size)
    acc = np.zeros(TERMS)
    bound_level = power_row(
        power_kind,
        power_params,
        set_mass(takeoff_kg, payload_kg, drops, acc),
        levels_ms,
        max_takeoff_kg,
        row,
        False,
    )
    lb_epm_all = row[bound_level] / levels_ms[bound_level] if bound_level >= 0 else 0.0
    return drops, have_pickups, lb_epm_all


@jit
def soonest_arrival_s(
    problem: KernelProblem, arrive: NDArray[np.float64], ready: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Per node ``i`` and node ``q``: a lower bound on the time (s) from a departure at ``i``
    to the arrival at waypoint ``q`` in any completion. Under cruise timing ``l_iq / v_top``
    (the triangle inequality); under flight timing the least, over the direct leg and every
    path through other waypoints, of the legs' least ready times and the stops' holds, then
    the last leg's least arrival, at any level: it assumes only that no time is negative."""
    size = problem.dist_m.shape[0]
    soon = np.empty((size, size))
    if not problem.flight:
        vtop = problem.levels_ms[problem.levels_ms.size - 1]
        for i in range(size):
            for q in range(size):
                soon[i, q] = problem.dist_m[i, q] / vtop
        return soon
    direct = np.empty((size, size))
    hop = np.full((size, size), INF)  # from a departure at i to the departure at waypoint r
    for i in range(size):
        for q in range(size):
            direct[i, q] = arrive[i, q].min()
            if q > 0 and q != i:
                hop[i, q] = ready[i, q].min() + problem.hold_s[q]
    for r in range(1, size):  # Floyd and Warshall, through the waypoints
        for i in range(size):
            for q in range(1, size):
                hop[i, q] = min(hop[i, q], hop[i, r] + hop[r, q])
    for i in range(size):
        for q in range(size):
            best = direct[i, q]
            for r in range(1, size):
                if r not in (q, i):
                    best = min(best, hop[i, r] + direct[r, q] - BOUND_SLACK)
            soon[i, q] = best
    return soon


@jit
def flight_home_bound_wh(problem: KernelProblem, lightest_kg: float) -> NDArray[np.float64]:
    """Per node, under flight timing: a lower bound on the energy (Wh) from a departure there
    to touchdown, over the direct leg home and every path through waypoints, each leg at its
    cheapest level at the lightest mass any flight reaches (``lightest_kg``: power grows with
    mass), plus the landing at that mass, lowered by :data:`BOUND_SLACK`. Zeros under cruise
    timing (its bound is per set, :func:`~.exact_sets.layer_tables`)."""
    size = problem.dist_m.shape[0]
    lb = np.zeros(size)
    if not problem.flight:
        return lb
    nlev = problem.levels_ms.size
    row = np.empty(nlev)
    ramp = np.empty(nlev)
    peak = np.empty(nlev)
    power_row(
        problem.power_kind,
        problem.power_params,
        lightest_kg,
        problem.levels_ms,
        problem.max_takeoff_kg,
        row,
        False,
    )
    hover = flight_row(problem, lightest_kg, ramp, peak)
    w = np.empty((size, size))
    for i in range(size):
        for r in range(size):
            w[i, r] = cheapest_leg(
                problem, lightest_kg, problem.dist_m[i, r], row, hover, ramp, peak
            )[0]
    home = w[:, 0].copy()
    for _ in range(size):  # Bellman and Ford: paths home through the waypoints
        for i in range(1, size):
            for r in range(1, size):
                if r != i:
                    home[i] = min(home[i], w[i, r] + home[r])
    land = landing_wh(problem, lightest_kg)
    for i in range(size):
        lb[i] = (home[i] + land) * (1.0 - BOUND_SLACK) if home[i] < INF else 0.0
    return lb


@jit
def run_bounds(problem: KernelProblem, drops: int) -> Bounds:
    """The run's :data:`Bounds`; ``drops`` is the bitmask of the waypoints that drop a parcel
    (the lightest mass: all of them dropped, no pickup)."""
    arrive, ready = leg_times(problem)
    soon = soonest_arrival_s(problem, arrive, ready)
    acc = np.zeros(TERMS)
    lightest = set_mass(problem.takeoff_kg, problem.payload_kg, drops, acc)
    return arrive, ready, soon, flight_home_bound_wh(problem, lightest), leg_parts(problem)
