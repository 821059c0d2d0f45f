"""Liu et al. (2017): a power consumption model fitted to a 3DR IRIS+ in flight.

Z. Liu, R. Sengupta, A. Kurzhanskiy, "A power consumption model for multi-rotor small
unmanned aircraft systems", ICUAS 2017. In steady level flight (no vertical speed) at airspeed
``V`` (m/s) with total mass ``m`` (kg), angle of attack ``alpha`` (radians here; profiles give
it in degrees and :func:`pack` converts):

- thrust ``T = sqrt((m g - c5 (V cos alpha)^2)^2 + (c6 V^2)^2)`` (N);
- induced power ``c1 T^(3/2)`` with ``c1 = k1 / k2`` (the level-flight limit of
  ``k1 T (V_vert / 2 + sqrt((V_vert / 2)^2 + T / k2^2))``);
- profile power ``c2 T^(3/2) + c3 (V cos alpha)^2 T^(1/2)``; parasitic power ``c4 V^3``.

``P = (c1 + c2) T^1.5 + c3 (V cos alpha)^2 T^0.5 + c4 V^3`` (W, battery power: the model was
fitted to measured battery power). Three bugs are common in public copies and are tested
against here: ``3/2`` written as integer division (``T^1``), ``alpha`` in degrees passed to
``cos`` as radians, and ``g`` missing from the weight term. The lift term
``m g - c5 (V cos alpha)^2`` is clamped at zero so power never falls with mass.

Liu's model has no thrust limit; the maximum speed here is where the thrust needed to carry
the weight and the parasitic drag ``D = c4 V^2`` (so that ``D V`` is the parasitic power),
``sqrt((m g)^2 + D^2)``, reaches the usable share of ``max_thrust_n``, capped at ``v_cap_ms``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.power._params import named_values

PARAM_NAMES: tuple[str, ...] = (
    "g_ms2",
    "k1",
    "k2",
    "c2",
    "c3",
    "c4",
    "c5",
    "c6",
    "angle_of_attack_deg",
    "max_thrust_n",
    "usable_thrust_fraction",
    "v_cap_ms",
)
# Packed vector: g, c1 (= k1 / k2), c2, c3, c4, c5, c6, alpha (rad), T_max, usable, v_cap.
G, C1, C2, C3, C4, C5, C6, ALPHA, T_MAX, T_USABLE, V_CAP = range(11)


@jit
def liu_thrust(p: NDArray[np.float64], mass_kg: float, speed_ms: float) -> float:
    """Thrust (N) of Liu's model at total mass (kg) and airspeed (m/s)."""
    vc = speed_ms * math.cos(p[ALPHA])
    lift = max(mass_kg * p[G] - p[C5] * vc * vc, 0.0)
    side = p[C6] * speed_ms * speed_ms
    return math.sqrt(lift * lift + side * side)


@jit
def liu_power(p: NDArray[np.float64], mass_kg: float, speed_ms: float) -> float:
    """Battery power (W) in level flight at total mass (kg) and airspeed (m/s)."""
    t = liu_thrust(p, mass_kg, speed_ms)
    vc = speed_ms * math.cos(p[ALPHA])
    return (
        (p[C1] + p[C2]) * t**1.5
        + p[C3] * vc * vc * math.sqrt(t)
        + p[C4] * speed_ms * speed_ms * speed_ms
    )


@jit
def liu_max_speed(p: NDArray[np.float64], mass_kg: float) -> float:
    """Fastest level speed (m/s): ``sqrt((m g)^2 + (c4 V^2)^2) <= usable T_max``; 0 if none."""
    weight = mass_kg * p[G]
    usable = p[T_USABLE] * p[T_MAX]
    if weight > usable:
        return 0.0
    if p[C4] <= 0.0:
        return p[V_CAP]
    drag_max = math.sqrt(usable * usable - weight * weight)
    return min(math.sqrt(drag_max / p[C4]), p[V_CAP])


def pack(params: dict[str, float]) -> NDArray[np.float64]:
    """Pack named parameters (:data:`PARAM_NAMES`; angle in degrees) into the kernel vector."""
    v = dict(zip(PARAM_NAMES, named_values(params, PARAM_NAMES), strict=True))
    if v["k2"] <= 0 or v["g_ms2"] <= 0 or v["max_thrust_n"] <= 0:
        raise ValueError("power_model.params: k2, g_ms2 and max_thrust_n must be > 0")
    vec = np.array(
        [
            v["g_ms2"],
            v["k1"] / v["k2"],
            v["c2"],
            v["c3"],
            v["c4"],
            v["c5"],
            v["c6"],
            math.radians(v["angle_of_attack_deg"]),
            v["max_thrust_n"],
            v["usable_thrust_fraction"],
            v["v_cap_ms"],
        ],
        dtype=np.float64,
    )
    if not np.all(np.isfinite(vec)):
        raise ValueError("power_model.params: values must be finite")
    vec.setflags(write=False)
    return vec
