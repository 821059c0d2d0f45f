"""Kinematics of a jerk-limited (S-curve) move from rest to rest along a straight line.

The classical seven-segment profile (see Biagiotti & Melchiorri, "Trajectory Planning for
Automatic Machines and Robots", Springer 2008, sec. 3.4, "Trajectory with double S velocity
profile"): acceleration ramps up at jerk ``j`` (m/s^3) to at most ``a`` (m/s^2), holds, ramps
down to reach the cruise speed ``v`` (m/s); braking mirrors it. With ``v * j >= a^2`` the
acceleration limit is reached and the ramp from rest to ``v`` lasts ``v / a + a / j`` s,
otherwise ``2 sqrt(v / j)`` s. The velocity curve of a ramp is point-symmetric about its
middle, so the ramp covers ``v T / 2`` metres, and a leg of length ``L`` that reaches ``v``
takes ``L / v + T`` seconds. A leg too short to reach ``v`` peaks at the speed whose two ramps
cover ``L`` exactly (closed form below).

Every function is a scalar formula compiled with :func:`uavplan._jit.jit` (plain Python
without numba) so that solver kernels can call it; :mod:`uavplan.flight.vector` wraps them
for numpy arrays.
"""

from __future__ import annotations

import math

from uavplan._jit import jit

_BISECT_STEPS = 60


@jit
def ramp_time_s(speed_ms: float, accel_ms2: float, jerk_ms3: float) -> float:
    """Duration (s) of a jerk-limited ramp from rest to ``speed_ms`` (or from it to rest)."""
    v = max(speed_ms, 0.0)
    if v * jerk_ms3 >= accel_ms2 * accel_ms2:
        return v / accel_ms2 + accel_ms2 / jerk_ms3
    return 2.0 * math.sqrt(v / jerk_ms3)


@jit
def ramp_distance_m(speed_ms: float, accel_ms2: float, jerk_ms3: float) -> float:
    """Distance (m) a ramp from rest to ``speed_ms`` covers: ``v T / 2``."""
    return 0.5 * max(speed_ms, 0.0) * ramp_time_s(speed_ms, accel_ms2, jerk_ms3)


@jit
def peak_speed_ms(distance_m: float, speed_ms: float, accel_ms2: float, jerk_ms3: float) -> float:
    """Highest speed (m/s) a rest-to-rest move over ``distance_m`` reaches with cruise speed
    ``speed_ms``: the cruise speed, or less on a leg too short for two full ramps."""
    length = max(distance_m, 0.0)
    if 2.0 * ramp_distance_m(speed_ms, accel_ms2, jerk_ms3) <= length:
        return speed_ms
    a, j = accel_ms2, jerk_ms3
    # Without reaching the acceleration limit: L = 2 v^(3/2) / sqrt(j).
    vp = (0.5 * length * math.sqrt(j)) ** (2.0 / 3.0)
    if vp * j > a * a:
        # Reaching it: L = v^2 / a + v a / j, the positive root.
        b = a / j
        vp = 0.5 * a * (-b + math.sqrt(b * b + 4.0 * length / a))
    return min(vp, speed_ms)


@jit
def move_time_s(distance_m: float, speed_ms: float, accel_ms2: float, jerk_ms3: float) -> float:
    """Duration (s) of a rest-to-rest move over ``distance_m`` (m) cruising at ``speed_ms``:
    ``L / v + T(v)`` when the cruise speed is reached, ``2 T(v_peak)`` otherwise."""
    if distance_m <= 0.0:
        return 0.0
    vp = peak_speed_ms(distance_m, speed_ms, accel_ms2, jerk_ms3)
    if vp <= 0.0:  # a distance so small that its peak speed underflows to zero
        return 0.0
    t_ramp = ramp_time_s(vp, accel_ms2, jerk_ms3)
    cruise = max(distance_m - 2.0 * ramp_distance_m(vp, accel_ms2, jerk_ms3), 0.0)
    return 2.0 * t_ramp + cruise / vp


@jit
def ramp_position_m(t_s: float, speed_ms: float, accel_ms2: float, jerk_ms3: float) -> float:
    """Distance (m) covered ``t_s`` seconds into a ramp from rest to ``speed_ms``."""
    v = max(speed_ms, 0.0)
    total = ramp_time_s(v, accel_ms2, jerk_ms3)
    t = min(max(t_s, 0.0), total)
    j = jerk_ms3
    ap = min(accel_ms2, math.sqrt(v * j))
    tj = ap / j
    if t <= tj:
        return j * t**3 / 6.0
    t2 = total - 2.0 * tj
    v1 = 0.5 * j * tj * tj
    x1 = j * tj**3 / 6.0
    if t <= tj + t2:
        u = t - tj
        return x1 + v1 * u + 0.5 * ap * u * u
    # last jerk segment, by the point symmetry of the ramp
    s = total - t
    return 0.5 * v * total - (v * s - j * s**3 / 6.0)


@jit
def ramp_speed_ms(t_s: float, speed_ms: float, accel_ms2: float, jerk_ms3: float) -> float:
    """Speed (m/s) ``t_s`` seconds into a ramp from rest to ``speed_ms``."""
    v = max(speed_ms, 0.0)
    total = ramp_time_s(v, accel_ms2, jerk_ms3)
    t = min(max(t_s, 0.0), total)
    j = jerk_ms3
    ap = min(accel_ms2, math.sqrt(v * j))
    tj = ap / j
    if t <= tj:
        return 0.5 * j * t * t
    if t <= total - tj:
        return 0.5 * j * tj * tj + ap * (t - tj)
    s = total - t
    return v - 0.5 * j * s * s


@jit
def time_to_go_s(radius_m: float, speed_ms: float, accel_ms2: float, jerk_ms3: float) -> float:
    """Seconds before the end of a braking ramp from ``speed_ms`` at which the vehicle is
    ``radius_m`` (m) from the end: the inverse of the mirrored :func:`ramp_position_m`."""
    total = ramp_time_s(speed_ms, accel_ms2, jerk_ms3)
    if radius_m <= 0.0:
        return 0.0
    if radius_m >= ramp_distance_m(speed_ms, accel_ms2, jerk_ms3):
        return total
    lo, hi = 0.0, total
    for _ in range(_BISECT_STEPS):
        mid = 0.5 * (lo + hi)
        if ramp_position_m(mid, speed_ms, accel_ms2, jerk_ms3) < radius_m:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@jit
def arrival_time_s(
    distance_m: float, speed_ms: float, accel_ms2: float, jerk_ms3: float, radius_m: float
) -> float:
    """Seconds from rest at the start until the vehicle is within ``radius_m`` (m) of the end
    of a rest-to-rest move over ``distance_m`` (m) at cruise speed ``speed_ms`` (m/s)."""
    if distance_m <= radius_m:
        return 0.0
    vp = peak_speed_ms(distance_m, speed_ms, accel_ms2, jerk_ms3)
    total = move_time_s(distance_m, speed_ms, accel_ms2, jerk_ms3)
    return total - time_to_go_s(radius_m, vp, accel_ms2, jerk_ms3)
