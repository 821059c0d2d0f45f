"""A power model fitted by regression: ``P(m, v) = sum_{i<=1, j<=3} c_ij m^i v^j``.

This is the form :mod:`uavplan.power.logs` fits to flight logs (battery power against total
mass ``m`` in kg and horizontal speed ``v`` in m/s): linear in mass at each speed, cubic in
speed (induced power falling, parasitic power rising as ``v^3``). The maximum speed is
``v_cap_ms`` up to ``max_mass_kg`` (the logs say nothing about the thrust limit), else 0.

Packed vector: ``c00, c01, c02, c03, c10, c11, c12, c13, v_cap_ms, max_mass_kg``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit

N_COEF = 8


@jit
def poly_power(p: NDArray[np.float64], mass_kg: float, speed_ms: float) -> float:
    """Power (W) at total mass (kg) and speed (m/s)."""
    v = speed_ms
    a = p[0] + v * (p[1] + v * (p[2] + v * p[3]))
    b = p[4] + v * (p[5] + v * (p[6] + v * p[7]))
    return a + mass_kg * b


@jit
def poly_max_speed(p: NDArray[np.float64], mass_kg: float) -> float:
    """``v_cap_ms`` (m/s) up to ``max_mass_kg``, else 0."""
    if mass_kg > p[9]:
        return 0.0
    return p[8]


def pack(coefs: list[list[float]], v_cap_ms: float, max_mass_kg: float) -> NDArray[np.float64]:
    """Pack ``coefs[i][j]`` (i = mass power 0..1, j = speed power 0..3) and the limits."""
    if len(coefs) != 2 or any(len(row) != 4 for row in coefs):
        raise ValueError("power_model.coefficients: needs 2 rows of 4 numbers (c_ij)")
    vec = np.array(
        [float(c) for row in coefs for c in row] + [float(v_cap_ms), float(max_mass_kg)],
        dtype=np.float64,
    )
    if not np.all(np.isfinite(vec)) or v_cap_ms <= 0:
        raise ValueError("power_model: coefficients must be finite and v_cap_ms > 0")
    vec.setflags(write=False)
    return vec
