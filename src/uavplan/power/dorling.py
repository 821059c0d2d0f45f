"""Dorling et al. (2017): ideal hover power of a multirotor, and its linear approximation.

K. Dorling, J. Heinrichs, G. G. Messier, S. Magierowski, "Vehicle routing problems for drone
delivery", IEEE Transactions on Systems, Man, and Cybernetics: Systems 47(1), 2017. From
momentum theory, the power to hover with total mass ``m`` (kg) is

    ``P = m^(3/2) sqrt(g^3 / (2 rho s n))``  (W)

with ``rho`` the air density (kg/m^3), ``s`` the area of one rotor disk (m^2) and ``n`` the
number of rotors; the paper takes it for flight at any speed (there is no speed term) and
approximates it, for their hexacopter, by the line ``P = alpha (m - W) + beta`` with the
frame mass ``W`` (kg), ``alpha = 46.7`` W/kg and ``beta = 26.9`` W.

With no speed term, energy per metre falls with speed: the fastest allowed level is always the
cheapest, and the endurance-optimal speed is any (the first grid speed). The model has no
drag either, so the maximum speed is ``v_cap_ms`` while the usable thrust carries the weight,
else 0.

Packed vector: ``linear`` (0 ideal, 1 linear), ``g``, ``rho``, ``s``, ``n``, ``W``, ``alpha``,
``beta``, ``max_thrust_n``, ``usable_thrust_fraction``, ``v_cap_ms``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.power._params import named_values

PARAM_NAMES: tuple[str, ...] = (
    "g_ms2",
    "air_density_kgm3",
    "rotor_disk_area_m2",
    "n_rotors",
    "frame_mass_kg",
    "linear_slope_w_per_kg",
    "linear_intercept_w",
    "max_thrust_n",
    "usable_thrust_fraction",
    "v_cap_ms",
)
LINEAR, G, RHO, S, N, W, ALPHA, BETA, T_MAX, T_USABLE, V_CAP = range(11)


@jit
def dorling_power(p: NDArray[np.float64], mass_kg: float, speed_ms: float) -> float:
    """Power (W) at total mass (kg); the speed (m/s) does not enter the model."""
    if p[LINEAR] > 0.5:
        return p[ALPHA] * (mass_kg - p[W]) + p[BETA]
    m = max(mass_kg, 0.0)
    return m * math.sqrt(m) * math.sqrt(p[G] ** 3 / (2.0 * p[RHO] * p[S] * p[N]))


@jit
def dorling_max_speed(p: NDArray[np.float64], mass_kg: float) -> float:
    """``v_cap_ms`` (m/s) when the usable thrust carries the weight at this mass, else 0."""
    if mass_kg * p[G] > p[T_USABLE] * p[T_MAX]:
        return 0.0
    return p[V_CAP]


def pack(params: dict[str, float], *, linear: bool) -> NDArray[np.float64]:
    """Pack named parameters (:data:`PARAM_NAMES`) into the kernel vector."""
    v = named_values(params, PARAM_NAMES)
    vec = np.array([1.0 if linear else 0.0, *v], dtype=np.float64)
    if not np.all(np.isfinite(vec)) or np.any(vec[[G, RHO, S, N, T_MAX]] <= 0):
        raise ValueError("power_model.params: values must be finite, geometry positive")
    if vec[ALPHA] < 0:
        raise ValueError("power_model.params.linear_slope_w_per_kg: must be >= 0")
    vec.setflags(write=False)
    return vec
