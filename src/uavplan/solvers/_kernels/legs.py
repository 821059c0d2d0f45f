"""A leg's and a stop's time (s) and energy (Wh) under the problem's timing, for every kernel.

Under ``cruise`` timing (the paper's) a leg of ``l`` m at ``v`` m/s takes ``l / v`` and
``P(m, v) l / v``, a stop hovers its ``service_s`` at the mass it arrived with. Under
``flight`` timing (:mod:`uavplan.flight`) the same calls give the flight model's figures: the
arrival (the deadline check) ``arrival_s(l, v)`` after departure, the next hold
``leg_s(l, v)`` after it, ``leg_energy_j(m, l, v)``; a stop hovers ``hold_s`` (the least
hold, whole seconds where the firmware stores them so) at the mass after its release; the
take-off's time and energy are the start (:attr:`KernelProblem.start_s`,
:attr:`KernelProblem.start_wh`) and the landing is added after the return leg
(:func:`landing_wh`).

Each function does the arithmetic of :func:`uavplan.schedule.evaluate` in its order, so a
kernel that adds ``leg_wh`` and then ``stop_wh`` (or ``landing_wh``) to its running energy
gets the evaluator's bits. A leg's time depends only on ``(l, v)`` and its energy only on
``(m, l, v)``, so every dominance rule of the exact kernels holds under both timings.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.flight.energy import (
    landing_energy_j,
    leg_energy_from_parts_j,
    leg_energy_j,
    leg_peak_ms,
    ramp_energy_j,
    stop_energy_j,
)
from uavplan.flight.params import ACCEL, JERK, START_DELAY
from uavplan.flight.phases import arrival_s, flown_speed_ms, leg_s, move_s
from uavplan.flight.profile import ramp_distance_m
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels.common import KernelProblem, jit_inline


@jit_inline
def leg_times_s(problem: KernelProblem, length_m: float, speed_ms: float) -> tuple[float, float]:
    """(arrival, ready) seconds after a leg's departure: when the stop counts as reached
    (its deadline is judged then) and when its hold starts counting (the next departure is
    ``ready + hold_s``). Both are ``l / v`` under cruise timing."""
    if problem.flight:
        fp = problem.flight_params
        return arrival_s(fp, length_m, speed_ms), leg_s(fp, length_m, speed_ms)
    dt = length_m / speed_ms
    return dt, dt


@jit_inline
def leg_wh(
    problem: KernelProblem, mass_kg: float, length_m: float, speed_ms: float, power_w: float
) -> float:
    """Energy (Wh) of a leg at ``mass_kg`` (kg); ``power_w`` is the cruise power at
    ``speed_ms`` and that mass (used under cruise timing only)."""
    if problem.flight:
        return (
            leg_energy_j(
                problem.flight_params,
                problem.power_kind,
                problem.power_params,
                mass_kg,
                length_m,
                speed_ms,
            )
            / 3600.0
        )
    return power_w * length_m / speed_ms / 3600.0


@jit
def flight_row(
    problem: KernelProblem,
    mass_kg: float,
    ramp_j: NDArray[np.float64],
    peak_power_w: NDArray[np.float64],
) -> float:
    """Under flight timing, fill per speed level ``k`` the energy (J) of one ramp to the
    level's flown speed and the power (W) at that speed, at ``mass_kg`` (kg): the parts of
    :func:`leg_wh_cached` for every leg long enough to reach its flown speed. Returns the
    hover power (W) at that mass. Does nothing but the hover power under cruise timing."""
    hover = power_at(problem.power_kind, problem.power_params, mass_kg, 0.0)
    if problem.flight:
        fp = problem.flight_params
        for k in range(problem.levels_ms.size):
            v = flown_speed_ms(fp, problem.levels_ms[k])
            ramp_j[k] = ramp_energy_j(
                problem.power_kind, problem.power_params, mass_kg, v, fp[ACCEL], fp[JERK]
            )
            peak_power_w[k] = power_at(problem.power_kind, problem.power_params, mass_kg, v)
    return hover


@jit_inline
def ramp_parts(
    problem: KernelProblem,
    mass_kg: float,
    peak_ms: float,
    level: int,
    ramp_j: NDArray[np.float64],
    peak_power_w: NDArray[np.float64],
) -> tuple[float, float]:
    """A flight leg's ramp energy (J) and power at its peak speed ``peak_ms`` (W), at
    ``mass_kg`` (kg) and speed level ``level``: the cached parts of :func:`flight_row` when the
    leg reaches the level's flown speed, else integrated at its lower peak (0, 0 for none)."""
    fp = problem.flight_params
    if peak_ms == flown_speed_ms(fp, problem.levels_ms[level]):
        return ramp_j[level], peak_power_w[level]
    if peak_ms > 0.0:
        kind, pp = problem.power_kind, problem.power_params
        return (
            ramp_energy_j(kind, pp, mass_kg, peak_ms, fp[ACCEL], fp[JERK]),
            power_at(kind, pp, mass_kg, peak_ms),
        )
    return 0.0, 0.0


@jit_inline
def leg_wh_cached(
    problem: KernelProblem,
    mass_kg: float,
    length_m: float,
    level: int,
    power_w: float,
    hover_w: float,
    ramp_j: NDArray[np.float64],
    peak_power_w: NDArray[np.float64],
) -> float:
    """:func:`leg_wh` at speed level ``level`` with the parts :func:`flight_row` filled for
    ``mass_kg`` (kg) and its hover power ``hover_w`` (W): the same bits, without the ramp's
    integral when the leg reaches its flown speed."""
    v = problem.levels_ms[level]
    if problem.flight:
        fp = problem.flight_params
        vp = leg_peak_ms(fp, length_m, v)
        ramp, peak = ramp_parts(problem, mass_kg, vp, level, ramp_j, peak_power_w)
        return leg_energy_from_parts_j(fp, hover_w, ramp, peak, vp, length_m, v) / 3600.0
    return power_w * length_m / v / 3600.0


PEAK, STILL, CRUISE = 0, 1, 2
"""Rows of :func:`leg_parts`: a leg's peak speed (m/s), its time in hover (s: the start delay
and whatever of the leg's time is not the move) and its length at the peak speed (m)."""


@jit
def leg_parts(problem: KernelProblem) -> NDArray[np.float64]:
    """Under flight timing, per leg ``(i, j)`` and speed level, the parts of its energy that do
    not depend on the mass (:data:`PEAK`, :data:`STILL`, :data:`CRUISE`), as
    :func:`uavplan.flight.energy.leg_energy_from_parts_j` computes them; a kernel that costs
    every leg at many masses computes them once (:func:`leg_wh_parts`). One unused entry
    under cruise timing."""
    if not problem.flight:
        return np.zeros((3, 1, 1, 1))
    fp = problem.flight_params
    size = problem.dist_m.shape[0]
    nlev = problem.levels_ms.size
    parts = np.zeros((3, size, size, nlev))
    for i in range(size):
        for j in range(size):
            length = problem.dist_m[i, j]
            for k in range(nlev):
                v = problem.levels_ms[k]
                vp = leg_peak_ms(fp, length, v)
                parts[PEAK, i, j, k] = vp
                parts[STILL, i, j, k] = fp[START_DELAY] + max(
                    leg_s(fp, length, v) - move_s(fp, length, v), 0.0
                )
                if length > 0.0 and vp > 0.0:
                    ramps = 2.0 * ramp_distance_m(vp, fp[ACCEL], fp[JERK])
                    parts[CRUISE, i, j, k] = max(length - ramps, 0.0)
    return parts


@jit_inline
def leg_wh_parts(
    problem: KernelProblem,
    parts: NDArray[np.float64],
    leg: tuple[int, int],
    mass_kg: float,
    level: int,
    hover_w: float,
    ramp_j: NDArray[np.float64],
    peak_power_w: NDArray[np.float64],
) -> float:
    """Flight timing: :func:`leg_wh_cached` of the leg ``(i, j)`` at speed level ``level``
    from its mass-free :func:`leg_parts`: the same bits, without timing the leg again."""
    i, j = leg
    vp = parts[PEAK, i, j, level]
    ramp, peak = ramp_parts(problem, mass_kg, vp, level, ramp_j, peak_power_w)
    e = hover_w * parts[STILL, i, j, level]
    if problem.dist_m[i, j] <= 0.0 or vp <= 0.0:
        return e / 3600.0
    e += 2.0 * ramp
    cruise = parts[CRUISE, i, j, level]
    if cruise > 0.0:
        e += peak * cruise / vp
    return e / 3600.0


@jit_inline
def hold_s(problem: KernelProblem, node: int) -> float:
    """Seconds a stop at ``node`` holds before the next departure (after ``ready``):
    ``service_s`` under cruise timing, the flight model's hold under flight timing."""
    return problem.hold_s[node]


@jit_inline
def stop_wh(problem: KernelProblem, node: int, arrived_kg: float, after_kg: float) -> float:
    """Energy (Wh) of the stop at ``node``: under cruise timing hover for ``service_s`` at
    the mass it arrived with (``arrived_kg``), under flight timing the hold at the mass
    after the release (``after_kg``)."""
    if problem.flight:
        return (
            stop_energy_j(
                problem.flight_params,
                problem.power_kind,
                problem.power_params,
                after_kg,
                problem.hold_s[node],
            )
            / 3600.0
        )
    sv = problem.service_s[node]
    if sv > 0:
        return power_at(problem.power_kind, problem.power_params, arrived_kg, 0.0) * sv / 3600.0
    return 0.0


@jit_inline
def landing_wh(problem: KernelProblem, mass_kg: float) -> float:
    """Energy (Wh) after the return leg at ``mass_kg`` (kg): the landing under flight timing,
    nothing under cruise timing (adding 0.0 leaves a sum's bits unchanged)."""
    if problem.flight:
        return (
            landing_energy_j(
                problem.flight_params,
                problem.power_kind,
                problem.power_params,
                mass_kg,
                problem.altitude_m,
                0.0,
            )
            / 3600.0
        )
    return 0.0
