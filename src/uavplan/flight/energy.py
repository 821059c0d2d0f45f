"""Energy (J) of the phases of :mod:`uavplan.flight.phases` with a profile's power model.

Assumptions, stated once:

- **cruise, acceleration and braking**: the power model's level-flight power at the speed
  actually flown at each instant, ``P(m, v(t))``, integrated over the jerk-limited profile
  (Simpson's rule, 32 panels per ramp); the kinetic energy ``m v^2 / 2`` (under 0.02 Wh for
  2 kg at 8 m/s) is not added;
- **climb**: hover power plus the power that lifts the weight, ``P(m, 0) + m g v_z``; the
  lift term integrates to ``m g h`` whatever the climb profile, and is taken without
  conversion losses (it is the mechanical minimum);
- **descent and landing**: hover power until touchdown, nothing after;
- **stops**: the settling is counted with the leg at the carried mass (about a second);
  the hold in hover power at the mass after the release (the mission releases on arrival,
  then hovers).

Every function is compiled like :mod:`uavplan.flight.phases`; ``kind`` and ``pp`` are the
power model's family code and parameter vector (:mod:`uavplan.power.kernel`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.flight.params import ACCEL, JERK, LIFTOFF_ALT, START_DELAY
from uavplan.flight.phases import (
    descent_s,
    effective_hold_s,
    flown_speed_ms,
    leg_s,
    move_s,
    takeoff_s,
)
from uavplan.flight.profile import (
    peak_speed_ms,
    ramp_distance_m,
    ramp_speed_ms,
    ramp_time_s,
)
from uavplan.power.kernel import PHYSICS, power_at
from uavplan.power.physics import physics_power_row

G_MS2 = 9.80665
"""Standard gravity (m/s^2)."""
_PANELS = 32


@jit
def ramp_energy_j(
    kind: int, pp: NDArray[np.float64], mass_kg: float, speed_ms: float, accel: float, jerk: float
) -> float:
    """Energy (J) of one jerk-limited ramp between rest and ``speed_ms`` (m/s). The physics
    model's powers at the rule's speeds are taken in one pass (the same bits)."""
    total = ramp_time_s(speed_ms, accel, jerk)
    if total <= 0.0:
        return 0.0
    h = total / _PANELS
    if kind == PHYSICS:
        speeds = np.empty(_PANELS + 1)
        speeds[0] = 0.0
        speeds[1] = speed_ms
        for i in range(1, _PANELS):
            speeds[i + 1] = ramp_speed_ms(i * h, speed_ms, accel, jerk)
        pw = np.empty(_PANELS + 1)
        physics_power_row(pp, mass_kg, speeds, _PANELS + 1, pw)
        acc = pw[0] + pw[1]
        for i in range(1, _PANELS):
            w = 4.0 if i % 2 == 1 else 2.0
            acc += w * pw[i + 1]
        return acc * h / 3.0
    acc = power_at(kind, pp, mass_kg, 0.0) + power_at(kind, pp, mass_kg, speed_ms)
    for i in range(1, _PANELS):
        v = ramp_speed_ms(i * h, speed_ms, accel, jerk)
        w = 4.0 if i % 2 == 1 else 2.0
        acc += w * power_at(kind, pp, mass_kg, v)
    return acc * h / 3.0


@jit
def leg_energy_from_parts_j(
    fp: NDArray[np.float64],
    hover_w: float,
    ramp_j: float,
    peak_power_w: float,
    peak_ms: float,
    distance_m: float,
    speed_ms: float,
) -> float:
    """Energy (J) of a leg (:func:`leg_energy_j`) from its parts at the leg's mass: the
    hover power ``hover_w`` (W), the energy ``ramp_j`` (J) of one ramp between rest and the
    peak speed ``peak_ms`` (m/s, :func:`uavplan.flight.profile.peak_speed_ms`) and the
    power ``peak_power_w`` (W) at that speed. Solver kernels that cache the parts per mass
    and speed level call it as :func:`leg_energy_j` does, so both give the same bits."""
    a, j = fp[ACCEL], fp[JERK]
    e = hover_w * (
        fp[START_DELAY]
        + max(leg_s(fp, distance_m, speed_ms) - move_s(fp, distance_m, speed_ms), 0.0)
    )
    if distance_m <= 0.0 or peak_ms <= 0.0:
        # no move, or a leg too short for its peak speed to be a positive double
        return e
    e += 2.0 * ramp_j
    cruise = max(distance_m - 2.0 * ramp_distance_m(peak_ms, a, j), 0.0)
    if cruise > 0.0:
        e += peak_power_w * cruise / peak_ms
    return e


@jit
def leg_peak_ms(fp: NDArray[np.float64], distance_m: float, speed_ms: float) -> float:
    """The highest speed (m/s) a leg of ``distance_m`` (m) commanded at ``speed_ms`` reaches
    (0 for a leg of no length): the flown speed, or less on a short leg."""
    if distance_m <= 0.0:
        return 0.0
    return peak_speed_ms(distance_m, flown_speed_ms(fp, speed_ms), fp[ACCEL], fp[JERK])


@jit
def leg_energy_j(
    fp: NDArray[np.float64],
    kind: int,
    pp: NDArray[np.float64],
    mass_kg: float,
    distance_m: float,
    speed_ms: float,
) -> float:
    """Energy (J) of a leg carrying total mass ``mass_kg`` (kg), from the end of the
    previous hold until the next hold starts counting (:func:`uavplan.flight.phases.leg_s`):
    the start delay in hover, two ramps and the cruise, then hover until the hold starts."""
    hover = power_at(kind, pp, mass_kg, 0.0)
    vp = leg_peak_ms(fp, distance_m, speed_ms)
    ramp = 0.0
    peak_power = 0.0
    if vp > 0.0:
        ramp = ramp_energy_j(kind, pp, mass_kg, vp, fp[ACCEL], fp[JERK])
        peak_power = power_at(kind, pp, mass_kg, vp)
    return leg_energy_from_parts_j(fp, hover, ramp, peak_power, vp, distance_m, speed_ms)


@jit
def stop_energy_j(
    fp: NDArray[np.float64], kind: int, pp: NDArray[np.float64], mass_kg: float, hold_s: float
) -> float:
    """Energy (J) of a stop's hold: hover at ``mass_kg`` (kg, after the release) for
    :func:`uavplan.flight.phases.effective_hold_s`."""
    return power_at(kind, pp, mass_kg, 0.0) * effective_hold_s(fp, hold_s)


@jit
def takeoff_energy_j(
    fp: NDArray[np.float64], kind: int, pp: NDArray[np.float64], mass_kg: float, altitude_m: float
) -> float:
    """Energy (J) of the take-off at ``mass_kg`` (kg): hover power for the climb's duration
    plus the weight lifted from lift-off to ``altitude_m`` (m), ``m g h``."""
    t = takeoff_s(fp, altitude_m)
    lift = mass_kg * G_MS2 * max(altitude_m - fp[LIFTOFF_ALT], 0.0)
    return power_at(kind, pp, mass_kg, 0.0) * t + lift


@jit
def landing_energy_j(
    fp: NDArray[np.float64],
    kind: int,
    pp: NDArray[np.float64],
    mass_kg: float,
    altitude_m: float,
    loiter_s: float,
) -> float:
    """Energy (J) from the end of the return leg to touchdown at ``mass_kg`` (kg): the
    loiter and the descent from ``altitude_m`` (m) in hover power."""
    t = max(loiter_s, 0.0) + descent_s(fp, altitude_m)
    return power_at(kind, pp, mass_kg, 0.0) * t
