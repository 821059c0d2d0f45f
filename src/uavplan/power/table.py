"""A power model given as a table: bilinear interpolation of power over (mass, speed).

Any power model, including one written by a user without a compiled kernel, can be turned
into a table (:func:`uavplan.power.models.tabulate`); the table *is* then the model, so the
solvers and the schedule evaluator still agree exactly.

Packed parameter vector, in order: ``n_m, n_v``, the mass grid (kg, increasing), the speed
grid (m/s, increasing), power (W) row-major over (mass, speed), and the maximum level speed
(m/s) at each grid mass. Outside the grid, values are clamped to its edge.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit


@jit
def _bracket(p: NDArray[np.float64], start: int, n: int, x: float) -> tuple[int, float]:
    """Index i and weight t with x = (1 - t) grid[i] + t grid[i+1], clamped to the grid."""
    if x <= p[start]:
        return 0, 0.0
    if x >= p[start + n - 1]:
        return n - 2, 1.0
    i = 0
    while p[start + i + 1] < x:
        i += 1
    x0 = p[start + i]
    x1 = p[start + i + 1]
    return i, (x - x0) / (x1 - x0)


@jit
def table_power(p: NDArray[np.float64], mass_kg: float, speed_ms: float) -> float:
    """Power (W) at total mass (kg) and speed (m/s), bilinear in the table."""
    n_m = int(p[0])
    n_v = int(p[1])
    im, tm = _bracket(p, 2, n_m, mass_kg)
    iv, tv = _bracket(p, 2 + n_m, n_v, speed_ms)
    base = 2 + n_m + n_v
    p00 = p[base + im * n_v + iv]
    p01 = p[base + im * n_v + iv + 1]
    p10 = p[base + (im + 1) * n_v + iv]
    p11 = p[base + (im + 1) * n_v + iv + 1]
    return (1 - tm) * ((1 - tv) * p00 + tv * p01) + tm * ((1 - tv) * p10 + tv * p11)


@jit
def table_max_speed(p: NDArray[np.float64], mass_kg: float) -> float:
    """Maximum level speed (m/s) at total mass (kg), linear in the table's mass grid."""
    n_m = int(p[0])
    n_v = int(p[1])
    im, tm = _bracket(p, 2, n_m, mass_kg)
    base = 2 + n_m + n_v + n_m * n_v
    return (1 - tm) * p[base + im] + tm * p[base + im + 1]


def pack(
    mass_grid_kg: NDArray[np.float64],
    speed_grid_ms: NDArray[np.float64],
    power_w: NDArray[np.float64],
    max_speed_ms: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Pack grids (1-D, increasing, >= 2 points), power (n_m, n_v) and max speeds (n_m,)."""
    m = np.asarray(mass_grid_kg, dtype=np.float64)
    v = np.asarray(speed_grid_ms, dtype=np.float64)
    pw = np.asarray(power_w, dtype=np.float64)
    vm = np.asarray(max_speed_ms, dtype=np.float64)
    if m.size < 2 or v.size < 2 or np.any(np.diff(m) <= 0) or np.any(np.diff(v) <= 0):
        raise ValueError("power table: grids need >= 2 strictly increasing points")
    if pw.shape != (m.size, v.size) or vm.shape != (m.size,):
        raise ValueError("power table: power must be (n_mass, n_speed), max speed (n_mass,)")
    vec = np.concatenate([[m.size, v.size], m, v, pw.ravel(), vm]).astype(np.float64)
    if not np.all(np.isfinite(vec)):
        raise ValueError("power table: values must be finite")
    vec.setflags(write=False)
    return vec
