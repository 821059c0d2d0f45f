"""The carried-mass bound of the bounded exact kernel
(:mod:`uavplan.solvers._kernels.exact_bounded`): the least energy of the legs of any
completion of a state, from the parcels it still carries.

A parcel still on board at waypoint j is carried at least the direct distance from j to
its stop (triangle inequality) or, if skipped, the whole way home. So at a distance x (m)
along any completion the mass is at least the lightest reachable mass plus the payloads of
the stops farther than x from j, a step function of x; power grows with mass, so each metre
costs at least the least energy per metre at that mass, and a completion of length at
least L (m) flies its legs for at least the integral of that rate over [0, L]. The rate is
read from a table of the least energy per metre on a grid of masses, taken at the grid
mass just below (a lower bound, as the rate grows with mass). The argument is in
:mod:`uavplan.solvers.exact`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.solvers._kernels.common import power_row

GRID = 1024
"""Mass steps of the energy-per-metre table (the table has one more entry)."""


@jit
def epm_grid(
    kind: int,
    p: NDArray[np.float64],
    levels: NDArray[np.float64],
    mtom: float,
    base: float,
    top: float,
    row: NDArray[np.float64],
) -> tuple[NDArray[np.float64], float]:
    """The least energy per metre (J/m) over the allowed levels at ``GRID + 1`` masses
    evenly from ``base`` to at least ``top`` (kg), and the step (kg). Where no level is
    allowed (no flight carries that mass) the entry repeats the one below."""
    step = max(top - base, 1e-9) / GRID
    grid = np.zeros(GRID + 1)
    for t in range(GRID + 1):
        k = power_row(kind, p, base + t * step, levels, mtom, row, False)
        if k >= 0:
            grid[t] = row[k] / levels[k]
        elif t > 0:
            grid[t] = grid[t - 1]
    return grid, step


@jit
def grid_epm(grid: NDArray[np.float64], base: float, step: float, mass: float) -> float:
    """The table's energy per metre (J/m) at the grid mass just below ``mass`` (kg), a
    little lower still so that rounding in ``mass`` never reads the step above."""
    t = int(np.floor((mass - base) / step - 1e-6))
    if t < 0:
        return grid[0] if mass >= base else 0.0
    return grid[min(t, grid.size - 1)]


@jit
def carried_profile(
    s: int,
    node: int,
    dist: NDArray[np.float64],
    pay: NDArray[np.float64],
    light_kg: float,
    lb_epm: float,
    grid: NDArray[np.float64],
    grid_at: tuple[float, float],
    pos: NDArray[np.float64],
    rate: NDArray[np.float64],
    area: NDArray[np.float64],
) -> int:
    """The step function of the least energy per metre along any completion of state
    (``s``, ``node``): ``pos[0] = 0 <= pos[1] <= ... <= pos[count]`` the direct distances
    (m) from ``node`` to the unvisited deliveries, ``rate[i]`` (J/m) the least energy per
    metre over ``[pos[i], pos[i + 1])`` (past ``pos[count]``: ``lb_epm``, that of
    ``light_kg``, the lightest reachable mass) and ``area[i]`` (J) the integral from 0 to
    ``pos[i]``. ``grid_at`` is the table's (base mass kg, step kg). Returns count."""
    n = dist.shape[0] - 1
    nd = 0
    for q in range(n):  # deliveries still on board, sorted by distance (insertion)
        if (s >> q) & 1 or pay[q + 1] <= 0:
            continue
        d = dist[node, q + 1]
        w = pay[q + 1]
        b = nd
        while b >= 1 and pos[b] > d:
            pos[b + 1] = pos[b]
            rate[b + 1] = rate[b]
            b -= 1
        pos[b + 1] = d
        rate[b + 1] = w  # the payload, for now
        nd += 1
    pos[0] = 0.0
    mass = light_kg
    base, step = grid_at
    for i in range(nd, -1, -1):  # on [pos[i], pos[i + 1]) the stops i + 1 .. nd are ahead
        w = rate[i]
        rate[i] = max(lb_epm, grid_epm(grid, base, step, mass)) if i < nd else lb_epm
        if i >= 1:
            mass += w
    area[0] = 0.0
    for i in range(nd):
        area[i + 1] = area[i] + rate[i] * (pos[i + 1] - pos[i])
    return nd


@jit
def profile_j(
    length: float,
    nd: int,
    pos: NDArray[np.float64],
    rate: NDArray[np.float64],
    area: NDArray[np.float64],
    at: int,
) -> tuple[float, int]:
    """The least energy (J) of ``length`` m of legs along the profile of
    :func:`carried_profile`, searching the step from ``at`` on (lengths asked in
    increasing order); returns it and the step."""
    i = at
    while i < nd and pos[i + 1] <= length:
        i += 1
    return area[i] + rate[i] * (length - pos[i]), i
