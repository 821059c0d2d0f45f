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
from uavplan.solvers._kernels.common import jit_inline, power_row

GRID = 256
"""Mass steps of the energy-per-metre table (the table has one more entry)."""


GridAt = tuple[
    float, float, int, NDArray[np.float64], NDArray[np.float64], float, NDArray[np.float64]
]
"""Where the energy-per-metre table of :func:`epm_grid` stands and how an entry is filled:
base mass (kg), step (kg), the power model (family and parameters), the speed levels
(m/s), the maximum take-off mass (kg) and a scratch row (one entry per level)."""


@jit
def epm_grid(
    kind: int,
    p: NDArray[np.float64],
    levels: NDArray[np.float64],
    mtom: float,
    base: float,
    top: float,
) -> tuple[NDArray[np.float64], GridAt]:
    """The table of the least energy per metre (J/m) over the allowed levels at ``GRID + 1``
    masses evenly from ``base`` to at least ``top`` (kg), with where it stands
    (:data:`GridAt`). Entries are filled when first read (:func:`grid_entry`; -1 until
    then): a solve reads a few of them, and a row of powers per mass for all of them would
    cost more than a small solve."""
    step = max(top - base, 1e-9) / GRID
    grid = np.full(GRID + 1, -1.0)
    return grid, (base, step, kind, p, levels, mtom, np.empty(levels.size))


@jit
def grid_entry(grid: NDArray[np.float64], at: GridAt, t: int) -> float:
    """Entry ``t`` of the table of :func:`epm_grid`, filled if not yet: the least energy per
    metre (J/m) at mass ``base + t step`` (kg); where no level is allowed (no flight
    carries that mass) the entry below's (0 below the first)."""
    if grid[t] >= 0.0:
        return grid[t]
    base, step, kind, p, levels, mtom, row = at
    u = t
    value = 0.0
    while True:
        if grid[u] >= 0.0:
            value = grid[u]
            break
        k = power_row(kind, p, base + u * step, levels, mtom, row, False)
        if k >= 0:
            value = row[k] / levels[k]
            break
        if u == 0:
            break
        u -= 1
    for w in range(u, t + 1):  # u is allowed (or the first); those above it are not
        grid[w] = value
    return value


@jit_inline
def grid_index(grid: NDArray[np.float64], base: float, step: float, mass: float) -> int:
    """The table's entry at the grid mass just below ``mass`` (kg), a little lower still so
    that rounding in ``mass`` never reads the step above; -1 below the table."""
    t = int(np.floor((mass - base) / step - 1e-6))
    if t < 0:
        return 0 if mass >= base else -1
    return min(t, grid.size - 1)


@jit_inline
def grid_epm(grid: NDArray[np.float64], at: GridAt, mass: float) -> float:
    """The table's energy per metre (J/m) at the grid mass just below ``mass`` (kg)
    (:func:`grid_index`; 0 below the table), filled if not yet."""
    t = grid_index(grid, at[0], at[1], mass)
    if t < 0:
        return 0.0
    return grid_entry(grid, at, t)


@jit_inline
def carried_profile(
    s: int,
    node: int,
    dist: NDArray[np.float64],
    pay: NDArray[np.float64],
    light: tuple[float, float],
    grid: NDArray[np.float64],
    grid_at: GridAt,
    reach: tuple[int, NDArray[np.float64], NDArray[np.float64]],
    work: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    spare: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    near: NDArray[np.int64],
) -> int:
    """The step function of the least energy per metre along any completion of state
    (``s``, ``node``), into ``work`` = (pos, rate, area): ``pos[0] = 0 <= pos[1] <= ...``
    its steps (m), ``rate[i]`` (J/m) the least energy per metre over ``[pos[i], pos[i + 1])``
    (past the last step: that of the lightest reachable mass) and ``area[i]`` (J) the
    integral from 0 to ``pos[i]``. ``light`` is the lightest reachable mass's (energy per
    metre J/m, mass kg), ``grid_at`` where the table stands (:data:`GridAt`), ``reach`` = (nu,
    ``far``, ``lp``): the number of unvisited waypoints, ``far[i]`` (i = 1 .. nu) a lower
    bound on the distance (m) flown to the i-th further stop and ``lp[k]`` the sum of the k
    least unvisited payloads (kg; pickups count 0). At a distance x the mass is at least
    the lightest plus the payloads of the deliveries farther than x from ``node`` (each is
    carried at least to its stop) and at least the lightest plus the ``lp`` of the stops
    that cannot have been reached by x (fewer than ``far`` allows), less those already
    counted as far. ``spare`` is scratch (three rows of ``2 n + 2``); ``near[node]`` lists
    the waypoints by distance from ``node``, ties by index
    (:func:`~.exact_bounded.node_orders`). Returns the number of steps."""
    lb_epm, light_kg = light
    nu, far, lp = reach
    pos, rate, area = work
    n = dist.shape[0] - 1
    base, step = grid_at[0], grid_at[1]
    dpos = area  # the deliveries by distance (m) and payload (kg), for now
    dpay = rate
    nd = 0
    for a in range(n):  # by distance from node, ties by index
        q = near[node, a]
        if (s >> q) & 1 or pay[q + 1] <= 0:
            continue
        nd += 1
        dpos[nd] = dist[node, q + 1]
        dpay[nd] = pay[q + 1]
    suffix, cuts, masses = spare  # suffix[i]: payloads of the deliveries i + 1 .. nd
    suffix[nd] = 0.0
    for i in range(nd, 0, -1):
        suffix[i - 1] = suffix[i] + dpay[i]
    i = 0  # deliveries passed
    h = 0  # stops that may have been reached
    x = 0.0
    count = 0
    while True:
        extra = max(0, nu - h - (nd - i))
        cuts[count] = x
        masses[count] = light_kg + suffix[i] + lp[extra]
        count += 1
        nxt_d = dpos[i + 1] if i < nd else np.inf
        nxt_h = far[h + 1] if h < nu else np.inf
        if nxt_d == np.inf and nxt_h == np.inf:
            break
        if nxt_d <= nxt_h:
            x = nxt_d
            i += 1
        else:
            x = nxt_h
            h += 1
    for c in range(count):
        pos[c] = cuts[c]
        m = masses[c]
        rate[c] = lb_epm
        if c < count - 1:
            t = grid_index(grid, base, step, m)
            if t >= 0:
                rate[c] = max(lb_epm, grid[t] if grid[t] >= 0.0 else grid_entry(grid, grid_at, t))
    area[0] = 0.0
    for c in range(count - 1):
        area[c + 1] = area[c] + rate[c] * (pos[c + 1] - pos[c])
    return count - 1


@jit_inline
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
