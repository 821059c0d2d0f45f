"""Evaluation of one tour (used by the annealer), with the same arithmetic as the evaluator."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from uavplan._jit import jit
from uavplan.carried_mass import (
    mass_add,
    mass_begin,
    mass_value,
)
from uavplan.power.kernel import power_at
from uavplan.solvers._kernels.common import (
    top_level,
)


@jit
def tour_eval(
    kind: int,
    p: NDArray[np.float64],
    dist: NDArray[np.float64],
    pay: NDArray[np.float64],
    dl: NDArray[np.float64],
    sv: NDArray[np.float64],
    levels: NDArray[np.float64],
    mtom: float,
    m0: float,
    perm: NDArray[np.int64],
    nv: int,
    lvl: NDArray[np.int64],
    used: NDArray[np.int64],
    mean_dl: float,
    acc: NDArray[np.float64],
) -> tuple[int, float, float, bool]:
    """Fly ``perm[:nv]`` (waypoint indices) at levels ``lvl`` (clipped to what each leg's
    mass allows, written to ``used``); ``acc`` is scratch for the carried mass. Returns
    (misses among visited, lateness: the sum of min(1, delay / mean_dl) over late stops,
    energy Wh, every leg flyable)."""
    nm = mass_begin(acc, m0)
    mass = mass_value(acc, nm)
    t = 0.0
    e = 0.0
    late = 0.0
    miss = 0
    prev = 0
    ok = True
    for pos in range(nv + 1):
        node = perm[pos] + 1 if pos < nv else 0
        top = top_level(kind, p, mass, levels, mtom)
        if top < 0:
            ok = False
            top = 0
        k = lvl[pos] if lvl[pos] <= top else top
        used[pos] = k
        v = levels[k]
        length = dist[prev, node]
        pw = power_at(kind, p, mass, v)
        t = t + length / v
        e = e + pw * length / v / 3600.0
        if node != 0:
            if t > dl[node]:
                miss += 1
                late += min(1.0, (t - dl[node]) / mean_dl)
            if sv[node] > 0:
                e = e + power_at(kind, p, mass, 0.0) * sv[node] / 3600.0
            t = t + sv[node]
            nm = mass_add(acc, nm, -pay[node])
            mass = mass_value(acc, nm)
        prev = node
    return miss, late, e, ok
