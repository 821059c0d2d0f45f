"""Durations (s) of the phases of a delivery flight, as compiled scalar formulas.

Every function takes the packed flight parameters ``fp``
(:meth:`uavplan.flight.params.FlightParams.packed`) and plain floats, so the schedule
evaluator and the solver kernels call the same code. The clock starts at lift-off.

A delivery flight, phase by phase:

1. **take-off** (:func:`takeoff_s`): vertical climb from lift-off to the cruise altitude: at
   ``tko_speed_ms`` up to ``tko_alt_low_m``, a speed rising linearly with altitude to
   ``climb_speed_ms`` at ``tko_alt_high_m``, then that speed and a jerk-limited stop at the
   top (without a graded band: a jerk-limited rest-to-rest climb), plus a fitted overhead;
2. **leg** from rest to rest (:func:`arrival_s`, :func:`leg_s`): ``start_delay_s``, then the
   jerk-limited move of :mod:`uavplan.flight.profile` at the flown speed
   ``speed_ratio * v``; the stop counts as reached (the plan's arrival) when the vehicle
   comes within ``radius_m``; the hold starts counting ``settle_s`` after the vehicle is at
   rest on the point (ArduCopter) or ``settle_s`` after the arrival (PX4, whose hold timer
   starts inside the acceptance radius; ``hold_from_radius``);
3. **stop** (:func:`effective_hold_s`): the hold, truncated to whole seconds where the
   firmware stores it so; then the next leg starts;
4. **landing** (:func:`landing_s`): from the end of the return leg (as :func:`leg_s`), an
   optional hover (``loiter_s``), then the descent: ``descent_speed_ms`` down to
   ``land_alt_high_m``, a speed falling linearly with altitude to ``land_speed_ms`` at
   ``land_alt_low_m``, that speed to the ground, plus a fitted overhead (land detection and
   disarm).

A leg's duration depends only on its distance and speed, a stop's only on its hold.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.flight.params import (
    ACCEL,
    ALTITUDE,
    CLIMB_ACCEL,
    CLIMB_JERK,
    CLIMB_SPEED,
    DESCENT_SPEED,
    HOLD_FROM_RADIUS,
    HOLD_WHOLE,
    JERK,
    LAND_ALT_HIGH,
    LAND_ALT_LOW,
    LAND_SPEED,
    LANDING_EXTRA,
    LIFTOFF_ALT,
    RADIUS,
    SETTLE,
    SPEED_RATIO,
    START_DELAY,
    TAKEOFF_EXTRA,
    TKO_ALT_HIGH,
    TKO_ALT_LOW,
    TKO_SPEED,
)
from uavplan.flight.profile import arrival_time_s, move_time_s, ramp_time_s


@jit
def graded_climb_s(
    h_from: float, h_to: float, z_lo: float, z_hi: float, v_lo: float, v_hi: float
) -> float:
    """Seconds to move vertically between altitudes ``h_from`` and ``h_to`` (m, either
    order) at a speed that is ``v_lo`` (m/s) below ``z_lo``, ``v_hi`` above ``z_hi`` and
    linear in altitude between: ``dt = dz / v(z)``, integrated in closed form."""
    a = min(h_from, h_to)
    b = max(h_from, h_to)
    total = 0.0
    # below z_lo
    lo_end = min(b, z_lo)
    if lo_end > a:
        total += (lo_end - a) / v_lo
    # the linear band
    band_a = max(a, z_lo)
    band_b = min(b, z_hi)
    if band_b > band_a:
        if abs(v_hi - v_lo) < 1e-12 or z_hi <= z_lo:
            total += (band_b - band_a) / v_lo
        else:
            slope = (v_hi - v_lo) / (z_hi - z_lo)
            va = v_lo + slope * (band_a - z_lo)
            vb = v_lo + slope * (band_b - z_lo)
            total += math.log(vb / va) / slope
    # above z_hi
    hi_start = max(a, z_hi)
    if b > hi_start:
        total += (b - hi_start) / v_hi
    return total


@jit
def takeoff_s(fp: NDArray[np.float64], altitude_m: float) -> float:
    """Seconds from lift-off until the take-off to ``altitude_m`` (m above home) completes."""
    h0 = fp[LIFTOFF_ALT]
    z_hi = max(fp[TKO_ALT_HIGH], h0)
    top = max(altitude_m, h0)
    graded_top = min(top, z_hi)
    t = graded_climb_s(h0, graded_top, fp[TKO_ALT_LOW], z_hi, fp[TKO_SPEED], fp[CLIMB_SPEED])
    rest = top - graded_top
    v, a, j = fp[CLIMB_SPEED], fp[CLIMB_ACCEL], fp[CLIMB_JERK]
    if z_hi > h0:
        # already climbing at v: cruise the rest, then brake (half a ramp's duration)
        t += rest / v + 0.5 * ramp_time_s(v, a, j)
    else:
        t += move_time_s(rest, v, a, j)
    return max(t + fp[TAKEOFF_EXTRA], 0.0)


@jit
def flown_speed_ms(fp: NDArray[np.float64], speed_ms: float) -> float:
    """Ground speed (m/s) flown in cruise for a commanded ``speed_ms``."""
    return speed_ms * fp[SPEED_RATIO]


@jit
def arrival_s(fp: NDArray[np.float64], distance_m: float, speed_ms: float) -> float:
    """Seconds from the end of the previous hold until the vehicle is within the acceptance
    radius of the next stop, ``distance_m`` (m) away, commanded at ``speed_ms`` (m/s)."""
    v = flown_speed_ms(fp, speed_ms)
    return fp[START_DELAY] + arrival_time_s(distance_m, v, fp[ACCEL], fp[JERK], fp[RADIUS])


@jit
def move_s(fp: NDArray[np.float64], distance_m: float, speed_ms: float) -> float:
    """Seconds from the end of the previous hold until the vehicle is at rest on the next
    stop: the start delay and the whole rest-to-rest move."""
    v = flown_speed_ms(fp, speed_ms)
    return fp[START_DELAY] + move_time_s(distance_m, v, fp[ACCEL], fp[JERK])


@jit
def leg_s(fp: NDArray[np.float64], distance_m: float, speed_ms: float) -> float:
    """Seconds from the end of the previous hold until the hold at the next stop starts
    counting: ``settle_s`` after :func:`move_s` or, with ``hold_from_radius``, after
    :func:`arrival_s`. The next departure is ``leg_s + effective_hold_s`` later."""
    if fp[HOLD_FROM_RADIUS] > 0.5:
        return arrival_s(fp, distance_m, speed_ms) + fp[SETTLE]
    return move_s(fp, distance_m, speed_ms) + fp[SETTLE]


@jit
def effective_hold_s(fp: NDArray[np.float64], hold_s: float) -> float:
    """The hold (s) the firmware flies for a commanded ``hold_s``: truncated to whole
    seconds where the firmware stores it so."""
    h = max(hold_s, 0.0)
    if fp[HOLD_WHOLE] > 0.5:
        return math.floor(h + 1e-9)
    return h


@jit
def descent_s(fp: NDArray[np.float64], altitude_m: float) -> float:
    """Seconds of the descent from ``altitude_m`` (m) to the ground, until touchdown."""
    return graded_climb_s(
        0.0,
        max(altitude_m, 0.0),
        fp[LAND_ALT_LOW],
        max(fp[LAND_ALT_HIGH], fp[LAND_ALT_LOW]),
        fp[LAND_SPEED],
        fp[DESCENT_SPEED],
    )


@jit
def landing_s(fp: NDArray[np.float64], altitude_m: float, loiter_s: float) -> float:
    """Seconds from the end of the return leg (:func:`leg_s` to home) until disarm:
    ``loiter_s`` of hover, the descent from ``altitude_m`` (m), the landing overhead."""
    return max(loiter_s, 0.0) + descent_s(fp, altitude_m) + fp[LANDING_EXTRA]


@jit
def mission_altitude_m(fp: NDArray[np.float64]) -> float:
    """The cruise altitude (m above home) the parameters were made for."""
    return fp[ALTITUDE]
