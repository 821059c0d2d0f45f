"""The paper's power form: thrust fraction(mass, speed) x current(thrust) x voltage.

Tsoutsouras, Story and Stanley-Marbell fit the thrust each motor needs, as a fraction of its
maximum, to simulated flights at varied payload and speed with piecewise-linear regression,
and map that fraction to current through a curve measured on a Crazyflie 2.0. Here:

- thrust fraction (0..1 of the per-motor maximum) is an additive piecewise-linear function
  ``f(m, v) = a0 + a_m m + a_v v + a_mv m v + sum_k b_k max(0, v - v_k)
  + sum_j c_j max(0, m - m_j)`` of total mass ``m`` (kg) and speed ``v`` (m/s), knots
  ``v_k`` (m/s) and ``m_j`` (kg);
- total current (A) is ``current_scale * interp(f, curve_fraction, curve_current_a)``, a
  piecewise-linear interpolation of a measured thrust-to-current curve, scaled to the vehicle;
- power (W) = battery voltage (V) x current (A).

The maximum level speed at a mass is the largest speed with ``f(m, v) <= max_thrust_fraction``
(found by bisection, assuming ``f`` grows with speed), capped at ``v_cap_ms``.

Packed parameter vector (for the kernels), in order: ``n_vk, n_mk, n_curve, a0, a_m, a_v,
a_mv, max_thrust_fraction, voltage_v, current_scale, v_cap_ms``, then ``v_k`` and ``b_k``,
``m_j`` and ``c_j``, ``curve_fraction`` and ``curve_current_a``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit

HEADER = 11
_BISECT_STEPS = 60


@jit
def thrust_fraction(p: NDArray[np.float64], mass_kg: float, speed_ms: float) -> float:
    """Thrust per motor as a fraction of its maximum at total mass (kg) and speed (m/s)."""
    n_vk = int(p[0])
    n_mk = int(p[1])
    f = p[3] + p[4] * mass_kg + p[5] * speed_ms + p[6] * mass_kg * speed_ms
    base = HEADER
    for k in range(n_vk):
        f = f + p[base + n_vk + k] * max(speed_ms - p[base + k], 0.0)
    base = HEADER + 2 * n_vk
    for j in range(n_mk):
        f = f + p[base + n_mk + j] * max(mass_kg - p[base + j], 0.0)
    return f


@jit
def tc_power(p: NDArray[np.float64], mass_kg: float, speed_ms: float) -> float:
    """Electrical power (W) at total mass (kg) and speed (m/s)."""
    n_vk = int(p[0])
    n_mk = int(p[1])
    n_c = int(p[2])
    start = HEADER + 2 * n_vk + 2 * n_mk
    f = thrust_fraction(p, mass_kg, speed_ms)
    # Piecewise-linear interpolation of the current curve, clamped at its ends.
    if f <= p[start]:
        current = p[start + n_c]
    elif f >= p[start + n_c - 1]:
        current = p[start + 2 * n_c - 1]
    else:
        i = start
        while p[i + 1] < f:
            i += 1
        x0 = p[i]
        x1 = p[i + 1]
        y0 = p[i + n_c]
        y1 = p[i + 1 + n_c]
        current = y0 + (y1 - y0) * (f - x0) / (x1 - x0)
    return p[8] * p[9] * current


@jit
def tc_max_speed(p: NDArray[np.float64], mass_kg: float) -> float:
    """Fastest level speed (m/s) with thrust fraction within its maximum; 0 if none (scalar)."""
    f_max = p[7]
    v_cap = p[10]
    if thrust_fraction(p, mass_kg, 0.0) > f_max:
        return 0.0
    if thrust_fraction(p, mass_kg, v_cap) <= f_max:
        return v_cap
    lo = 0.0
    hi = v_cap
    for _ in range(_BISECT_STEPS):
        mid = 0.5 * (lo + hi)
        if thrust_fraction(p, mass_kg, mid) <= f_max:
            lo = mid
        else:
            hi = mid
    return lo


def pack(
    *,
    intercept: float,
    mass_coef: float,
    speed_coef: float,
    mass_speed_coef: float,
    speed_knots: Sequence[tuple[float, float]],
    mass_knots: Sequence[tuple[float, float]],
    curve_fraction: Sequence[float],
    curve_current_a: Sequence[float],
    max_thrust_fraction: float,
    voltage_v: float,
    current_scale: float,
    v_cap_ms: float,
) -> NDArray[np.float64]:
    """Pack the model's coefficients into the kernel vector (see the module docstring)."""
    xs = np.asarray(curve_fraction, dtype=np.float64)
    ys = np.asarray(curve_current_a, dtype=np.float64)
    if xs.ndim != 1 or xs.shape != ys.shape or xs.size < 2:
        raise ValueError("power_model.current_curve: needs two equal-length lists of >= 2 points")
    if np.any(np.diff(xs) <= 0):
        raise ValueError("power_model.current_curve.thrust_fraction: must increase strictly")
    head = [
        len(speed_knots),
        len(mass_knots),
        xs.size,
        intercept,
        mass_coef,
        speed_coef,
        mass_speed_coef,
        max_thrust_fraction,
        voltage_v,
        current_scale,
        v_cap_ms,
    ]
    body: list[float] = [float(h) for h in head]
    body += [float(k) for k, _ in speed_knots] + [float(c) for _, c in speed_knots]
    body += [float(k) for k, _ in mass_knots] + [float(c) for _, c in mass_knots]
    body += xs.tolist() + ys.tolist()
    vec = np.array(body, dtype=np.float64)
    if not np.all(np.isfinite(vec)):
        raise ValueError("power_model: coefficients must be finite numbers")
    if voltage_v <= 0 or current_scale <= 0 or not 0 < max_thrust_fraction <= 1.5:
        raise ValueError("power_model: voltage, current_scale and max_thrust_fraction must be > 0")
    vec.setflags(write=False)
    return vec
