"""Dispatch from a model family code to its compiled power formula.

Every shipped power model is a family code (``kind``) plus a packed parameter vector. The
solver kernels and the schedule evaluator both call :func:`power_at` and
:func:`max_speed_at`, so a plan's energy is computed by one piece of code wherever it is.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.power.dorling import dorling_max_speed, dorling_power
from uavplan.power.liu import liu_max_speed, liu_power
from uavplan.power.physics import physics_max_speed, physics_power
from uavplan.power.poly import poly_max_speed, poly_power
from uavplan.power.table import table_max_speed, table_power
from uavplan.power.thrust_current import tc_max_speed, tc_power

PHYSICS = 0
THRUST_CURRENT = 1
TABLE = 2
LIU = 3
DORLING = 4
POLY = 5


@jit
def power_at(kind: int, p: NDArray[np.float64], mass_kg: float, speed_ms: float) -> float:
    """Electrical power (W) of model family ``kind`` at total mass (kg) and speed (m/s)."""
    if kind == PHYSICS:
        return physics_power(p, mass_kg, speed_ms)
    if kind == THRUST_CURRENT:
        return tc_power(p, mass_kg, speed_ms)
    if kind == LIU:
        return liu_power(p, mass_kg, speed_ms)
    if kind == DORLING:
        return dorling_power(p, mass_kg, speed_ms)
    if kind == POLY:
        return poly_power(p, mass_kg, speed_ms)
    return table_power(p, mass_kg, speed_ms)


@jit
def max_speed_at(kind: int, p: NDArray[np.float64], mass_kg: float) -> float:
    """Fastest level speed (m/s) of model family ``kind`` at total mass (kg)."""
    if kind == PHYSICS:
        return physics_max_speed(p, mass_kg)
    if kind == THRUST_CURRENT:
        return tc_max_speed(p, mass_kg)
    if kind == LIU:
        return liu_max_speed(p, mass_kg)
    if kind == DORLING:
        return dorling_max_speed(p, mass_kg)
    if kind == POLY:
        return poly_max_speed(p, mass_kg)
    return table_max_speed(p, mass_kg)


@jit
def power_many(
    kind: int, p: NDArray[np.float64], mass_kg: NDArray[np.float64], speed_ms: NDArray[np.float64]
) -> NDArray[np.float64]:
    """:func:`power_at` over two flat arrays of equal length (W)."""
    out = np.empty(mass_kg.size)
    for i in range(mass_kg.size):
        out[i] = power_at(kind, p, mass_kg[i], speed_ms[i])
    return out


@jit
def max_speed_many(
    kind: int, p: NDArray[np.float64], mass_kg: NDArray[np.float64]
) -> NDArray[np.float64]:
    """:func:`max_speed_at` over a flat array (m/s)."""
    out = np.empty(mass_kg.size)
    for i in range(mass_kg.size):
        out[i] = max_speed_at(kind, p, mass_kg[i])
    return out
