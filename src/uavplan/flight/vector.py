"""The phase formulas over numpy arrays: distances (m), speeds (m/s), masses (kg), holds (s).

Arguments broadcast together; a scalar result comes back as a float.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavplan._jit import jit
from uavplan.flight import energy, phases

FloatOrArray = float | NDArray[np.float64]


@jit
def _leg_many(
    fp: NDArray[np.float64], d: NDArray[np.float64], v: NDArray[np.float64], which: int
) -> NDArray[np.float64]:
    out = np.empty(d.size)
    for i in range(d.size):
        if which == 0:
            out[i] = phases.leg_s(fp, d[i], v[i])
        else:
            out[i] = phases.arrival_s(fp, d[i], v[i])
    return out


@jit
def _energy_many(
    fp: NDArray[np.float64],
    kind: int,
    pp: NDArray[np.float64],
    m: NDArray[np.float64],
    d: NDArray[np.float64],
    v: NDArray[np.float64],
) -> NDArray[np.float64]:
    out = np.empty(d.size)
    for i in range(d.size):
        out[i] = energy.leg_energy_j(fp, kind, pp, m[i], d[i], v[i])
    return out


def _flat(*xs: ArrayLike) -> tuple[tuple[int, ...], list[NDArray[np.float64]]]:
    arrs = np.broadcast_arrays(*(np.asarray(x, np.float64) for x in xs))
    return arrs[0].shape, [np.ascontiguousarray(a).ravel() for a in arrs]


def _shape(x: NDArray[np.float64], shape: tuple[int, ...]) -> FloatOrArray:
    return float(x[0]) if shape == () else x.reshape(shape)


def leg_s(fp: NDArray[np.float64], distance_m: ArrayLike, speed_ms: ArrayLike) -> FloatOrArray:
    """:func:`uavplan.flight.phases.leg_s` elementwise (s)."""
    shape, (d, v) = _flat(distance_m, speed_ms)
    return _shape(_leg_many(fp, d, v, 0), shape)


def arrival_s(fp: NDArray[np.float64], distance_m: ArrayLike, speed_ms: ArrayLike) -> FloatOrArray:
    """:func:`uavplan.flight.phases.arrival_s` elementwise (s)."""
    shape, (d, v) = _flat(distance_m, speed_ms)
    return _shape(_leg_many(fp, d, v, 1), shape)


def leg_energy_j(
    fp: NDArray[np.float64],
    kind: int,
    pp: NDArray[np.float64],
    mass_kg: ArrayLike,
    distance_m: ArrayLike,
    speed_ms: ArrayLike,
) -> FloatOrArray:
    """:func:`uavplan.flight.energy.leg_energy_j` elementwise (J)."""
    shape, (m, d, v) = _flat(mass_kg, distance_m, speed_ms)
    return _shape(_energy_many(fp, kind, pp, m, d, v), shape)
