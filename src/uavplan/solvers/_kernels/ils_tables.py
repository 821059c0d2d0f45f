"""Iterated local search, part 1: the random stream and the screening tables over the carried
mass (see :mod:`uavplan.solvers._kernels.ils`).

Under ``cruise`` timing a leg of ``l`` m at level ``k`` takes ``l / v_k`` s and
``P(m, v_k) l / v_k`` J, so a table of the energy per metre per mass and level screens it.
Under ``flight`` timing (:mod:`uavplan.flight`) a leg long enough to reach its flown speed
``v_f = speed_ratio v_k`` (at least two full ramps, :attr:`Screen.lmin_m`) still costs an
affine function of its length: the start delay and the settling in hover, two ramps, the
power at ``v_f`` over what the ramps leave of the leg, so the tables hold that function's
intercept (:attr:`Screen.e0_wh`) beside its slope, and its times are ``l / v_f`` plus a
constant per level; a shorter leg's times and energy are those of the flight model itself
(:func:`uavplan.solvers._kernels.legs.leg_wh`) on a grid of lengths and masses per level,
interpolated (no call to it in the search's innermost loop, which stays lean). A stop
hovers its hold at the mass after the release, and the landing follows the return leg. The
tables only steer the search: every plan that may become the best is judged exactly.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.flight.energy import ramp_energy_j
from uavplan.flight.params import ACCEL, JERK, START_DELAY
from uavplan.flight.phases import (
    arrival_s,
    descent_s,
    effective_hold_s,
    flown_speed_ms,
    leg_s,
    move_s,
)
from uavplan.flight.profile import ramp_distance_m
from uavplan.solvers._kernels.common import (
    INF,
    KernelProblem,
    jit_inline,
    power_grid,
    top_level,
)
from uavplan.solvers._kernels.legs import leg_wh

GRID = 129
"""Masses (grid points) in the power tables. 129 (was 513) gives the same plans on every
shipped instance (paper suite, scaling suite to n = 100, and under flight timing; the
tables only steer the search) and builds the tables in a quarter of the time (0.07 ms
against 0.23 ms at n = 10, docs/performance.md)."""
NEAR = 16
"""Nearest neighbours per waypoint that the order moves join it to (granular moves)."""
RESTART_AFTER = 40
"""Kicks without a new best after which the walk restarts from the best."""
BIG = 1 << 30
"""Misses of a candidate that is out of the running (over its cap, the budget, or unflyable)."""
SHORT_LENGTHS = 33
"""Lengths (grid points, from 0 to the shortest long leg) in a level's short-leg tables."""
SHORT_MASSES = 17
"""Masses (grid points) in a level's short-leg energy table."""
LONG_LEG_M = 1000.0
"""Length (m) beyond the two ramps at which a level's flight time offsets are measured (any
length that reaches the flown speed gives the same offsets)."""


class Screen(NamedTuple):
    """What the candidate screening (:mod:`uavplan.solvers._kernels.ils_judge`) judges with."""

    dist_m: NDArray[np.float64]
    """Leg lengths (m), (n + 1) x (n + 1)."""
    payload_kg: NDArray[np.float64]
    """Parcel mass (kg) dropped per node."""
    deadline_s: NDArray[np.float64]
    """Deadline (s after the start) per node."""
    hold_s: NDArray[np.float64]
    """Seconds per node from a stop's ``ready`` to the next departure."""
    stop_s: NDArray[np.float64]
    """Seconds of hover a stop's energy counts per node (``service_s`` under cruise timing,
    the hold the firmware flies under flight timing)."""
    inv_v: NDArray[np.float64]
    """Seconds per metre per level: ``1 / v`` (cruise) or ``1 / v_f`` (flight)."""
    epm_wh: NDArray[np.float64]
    """Energy per metre (Wh/m) per grid mass and level (inf where not allowed)."""
    e0_wh: NDArray[np.float64]
    """Energy (Wh) of a long flight-timed leg of no cruise length per grid mass and level."""
    hov_wh: NDArray[np.float64]
    """Hover energy per second (Wh/s) per grid mass."""
    topc: NDArray[np.int64]
    """Per cell between grid points ``g`` and ``g + 1``: the fastest level allowed at both
    ends (-1 if none)."""
    retc: NDArray[np.int64]
    """Per cell: the level of least energy per metre allowed at both ends (cruise return)."""
    nd: NDArray[np.bool_]
    """Per cell and level: whether the speed move tries the level (under cruise timing, not
    dominated at the cell's lower end: no faster level costs no more per metre)."""
    budget_wh: float
    """Energy (Wh) the flight may use."""
    m_lo: float
    """Lightest mass (kg) of the grid."""
    inv_step: float
    """Grid points per kg."""
    mode: NDArray[np.float64]
    """Timing marker (:func:`timing_mode`): 1-D under cruise timing, 2-D under flight timing.
    Its number of dimensions is part of the compiled type, so each timing gets a search of
    its own, compiled with the other's branch removed (:func:`is_flight`): the cruise
    search's innermost loop then holds no flight terms, which would slow it even skipped."""
    arr_off_s: NDArray[np.float64]
    """Per level: a long leg's arrival minus ``l / v_f`` (s; flight timing)."""
    rdy_off_s: NDArray[np.float64]
    """Per level: a long leg's ready time minus ``l / v_f`` (s; flight timing)."""
    lmin_m: NDArray[np.float64]
    """Per level: the shortest leg (m) that reaches the flown speed (flight timing)."""
    land_s: float
    """Seconds of hover the landing costs after the return leg (flight timing; else 0)."""
    start_s: float
    """Time (s) of the first departure."""
    start_wh: float
    """Energy (Wh) used before the first departure."""
    short_s: NDArray[np.float64]
    """Per level, on :data:`SHORT_LENGTHS` lengths from 0 to :attr:`lmin_m`: a short leg's
    arrival and ready times (s), level x length x 2 (flight timing)."""
    short_wh: NDArray[np.float64]
    """Per level, on :data:`SHORT_MASSES` masses from :attr:`m_lo` to the heaviest and
    :data:`SHORT_LENGTHS` lengths: a short leg's energy (Wh), level x mass x length."""
    short_inv_step: float
    """Short-leg grid masses per kg."""
    short_per_m: NDArray[np.float64]
    """Per level: short-leg grid lengths per metre."""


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
def mass_grid(
    problem: KernelProblem, m_lo: float, m_hi: float
) -> tuple[
    NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64],
    NDArray[np.bool_],
]:  # fmt: skip
    """On ``GRID`` masses from ``m_lo`` to ``m_hi`` (kg): energy per metre per level (Wh/m,
    inf where not allowed), the long-leg intercept under flight timing (Wh; zeros under
    cruise), hover energy per second (Wh/s), the fastest level allowed and, under cruise
    timing, the levels no faster level beats on energy per metre (those
    :func:`~uavplan.solvers._kernels.common.power_row` keeps when it prunes; under flight
    timing every allowed level). The powers come from
    :func:`~uavplan.solvers._kernels.common.power_grid` (the same bits as ``power_at``)."""
    kind, pp, levels = problem.power_kind, problem.power_params, problem.levels_ms
    fp = problem.flight_params
    nlev = levels.size
    epm = np.empty((GRID, nlev))
    e0 = np.zeros((GRID, nlev))
    hov = np.empty(GRID)
    top = np.empty(GRID, dtype=np.int64)
    keep = np.zeros((GRID, nlev), dtype=np.bool_)
    extra = flight_extra_s(problem)
    step = (m_hi - m_lo) / (GRID - 1)
    masses = np.empty(GRID)
    for g in range(GRID):
        masses[g] = m_lo + g * step
    speeds = np.zeros(nlev + 1)  # the flown speed per level, then hover
    for k in range(nlev):
        speeds[k] = flown_speed_ms(fp, levels[k]) if problem.flight else levels[k]
    power = np.empty((GRID, nlev + 1))
    power_grid(kind, pp, masses, speeds, power)
    for g in range(GRID):
        m = masses[g]
        top[g] = top_level(kind, pp, m, levels, problem.max_takeoff_kg)
        hover = power[g, nlev]
        best_epm = INF
        for k in range(nlev - 1, -1, -1):
            if k > top[g]:
                epm[g, k] = INF
                e0[g, k] = INF
            elif problem.flight:
                v = speeds[k]
                pw = power[g, k]
                ramp = ramp_energy_j(kind, pp, m, v, fp[ACCEL], fp[JERK])
                epm[g, k] = pw / v / 3600.0
                e0[g, k] = (hover * extra[k] + 2.0 * ramp - pw * lmin_of(fp, v) / v) / 3600.0
                keep[g, k] = True
            else:
                per_m = power[g, k] / levels[k]  # power_row's pruning test
                epm[g, k] = per_m / 3600.0
                keep[g, k] = per_m < best_epm
                best_epm = min(best_epm, per_m)
        hov[g] = hover / 3600.0
    return epm, e0, hov, top, keep


@jit_inline
def lmin_of(fp: NDArray[np.float64], flown_ms: float) -> float:
    """Shortest leg (m) that reaches the flown speed ``flown_ms`` (m/s): two full ramps."""
    return 2.0 * ramp_distance_m(flown_ms, fp[ACCEL], fp[JERK])


@jit
def flight_extra_s(problem: KernelProblem) -> NDArray[np.float64]:
    """Per level: the seconds a long flight-timed leg hovers (the start delay and the
    settling, :func:`uavplan.flight.energy.leg_energy_from_parts_j`); zeros under cruise."""
    levels = problem.levels_ms
    fp = problem.flight_params
    out = np.zeros(levels.size)
    if problem.flight:
        for k in range(levels.size):
            length = lmin_of(fp, flown_speed_ms(fp, levels[k])) + LONG_LEG_M
            settle = leg_s(fp, length, levels[k]) - move_s(fp, length, levels[k])
            out[k] = fp[START_DELAY] + max(settle, 0.0)
    return out


@jit
def cell_levels(
    problem: KernelProblem,
    epm: NDArray[np.float64],
    top: NDArray[np.int64],
    keep: NDArray[np.bool_],
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
    """Per cell between grid points ``g`` and ``g + 1``: the fastest level allowed at both
    ends (-1 if none), the level of least energy per metre allowed at both ends, and the
    levels the speed move tries (:attr:`Screen.nd`: those of ``keep`` at the cell's lighter
    end, :func:`mass_grid`)."""
    nlev = problem.levels_ms.size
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
        for k in range(tk + 1):
            # energy per metre says nothing of a flight-timed leg's energy: try every level
            nd[c, k] = keep[c, k]
    return topc, retc, nd


@jit
def flight_times(
    problem: KernelProblem,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Per level: seconds per metre, a long leg's arrival and ready offsets (s) and the
    shortest long leg (m); ``1 / v``, zeros and zeros under cruise timing."""
    levels = problem.levels_ms
    fp = problem.flight_params
    nlev = levels.size
    inv_v = 1.0 / levels
    arr_off = np.zeros(nlev)
    rdy_off = np.zeros(nlev)
    lmin = np.zeros(nlev)
    if problem.flight:
        for k in range(nlev):
            v = flown_speed_ms(fp, levels[k])
            lmin[k] = lmin_of(fp, v)
            length = lmin[k] + LONG_LEG_M
            inv_v[k] = 1.0 / v
            arr_off[k] = arrival_s(fp, length, levels[k]) - length / v
            rdy_off[k] = leg_s(fp, length, levels[k]) - length / v
    return inv_v, arr_off, rdy_off, lmin


@jit
def short_tables(
    problem: KernelProblem, lmin: NDArray[np.float64], m_lo: float, m_hi: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:attr:`Screen.short_s` and :attr:`Screen.short_wh` (empty under cruise timing), from
    the flight model's own leg times and energy."""
    if not problem.flight:
        return np.zeros((1, 1, 2)), np.zeros((1, 1, 1))
    levels = problem.levels_ms
    fp = problem.flight_params
    nlev = levels.size
    times = np.empty((nlev, SHORT_LENGTHS, 2))
    wh = np.empty((nlev, SHORT_MASSES, SHORT_LENGTHS))
    for k in range(nlev):
        for i in range(SHORT_LENGTHS):
            length = lmin[k] * i / (SHORT_LENGTHS - 1)
            times[k, i, 0] = arrival_s(fp, length, levels[k])
            times[k, i, 1] = leg_s(fp, length, levels[k])
            for g in range(SHORT_MASSES):
                m = m_lo + (m_hi - m_lo) * g / (SHORT_MASSES - 1)
                wh[k, g, i] = leg_wh(problem, m, length, levels[k], 0.0)
    return times, wh


def timing_mode(problem: KernelProblem) -> NDArray[np.float64]:
    """The :attr:`Screen.mode` marker of ``problem``'s timing."""
    return np.zeros((1, 1)) if problem.flight else np.zeros(1)


@jit_inline
def is_flight(sc: Screen) -> bool:
    """Whether ``sc`` screens a flight-timed problem (a constant of the compiled type)."""
    return sc.mode.ndim == 2


@jit
def screen_tables(
    problem: KernelProblem, m_lo: float, m_hi: float, mode: NDArray[np.float64]
) -> Screen:
    """The screening tables of ``problem`` over carried masses ``m_lo`` to ``m_hi`` (kg), with
    its timing marker ``mode`` (:func:`timing_mode`)."""
    epm, e0, hov, top, keep = mass_grid(problem, m_lo, m_hi)
    topc, retc, nd = cell_levels(problem, epm, top, keep)
    inv_v, arr_off, rdy_off, lmin = flight_times(problem)
    short_s, short_wh = short_tables(problem, lmin, m_lo, m_hi)
    stop_s = problem.service_s.copy()
    land_s = 0.0
    if problem.flight:
        fp = problem.flight_params
        for node in range(stop_s.size):
            stop_s[node] = effective_hold_s(fp, problem.hold_s[node])
        land_s = descent_s(fp, problem.altitude_m)
    return Screen(
        problem.dist_m,
        problem.payload_kg,
        problem.deadline_s,
        problem.hold_s,
        stop_s,
        inv_v,
        epm,
        e0,
        hov,
        topc,
        retc,
        nd,
        problem.budget_wh,
        m_lo,
        (GRID - 1) / (m_hi - m_lo),
        mode,
        arr_off,
        rdy_off,
        lmin,
        land_s,
        problem.start_s,
        problem.start_wh,
        short_s,
        short_wh,
        (SHORT_MASSES - 1) / (m_hi - m_lo),
        (SHORT_LENGTHS - 1) / np.maximum(lmin, 1e-9),
    )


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
