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
    KernelProblem,
    top_level,
)


@jit
def tour_eval(
    problem: KernelProblem,
    perm: NDArray[np.int64],
    nv: int,
    lvl: NDArray[np.int64],
    used: NDArray[np.int64],
    mean_deadline_s: float,
    acc: NDArray[np.float64],
) -> tuple[int, float, float, bool]:
    """Fly ``perm[:nv]`` (waypoint indices) at levels ``lvl`` (clipped to what each leg's
    mass allows, written to ``used``); ``acc`` is scratch for the carried mass. Returns
    (misses among visited, lateness: the sum of min(1, delay / mean_deadline_s) over late stops,
    energy Wh, every leg flyable)."""
    power_kind = problem.power_kind
    power_params = problem.power_params
    dist_m = problem.dist_m
    payload_kg = problem.payload_kg
    deadline_s = problem.deadline_s
    service_s = problem.service_s
    levels_ms = problem.levels_ms
    max_takeoff_kg = problem.max_takeoff_kg
    takeoff_kg = problem.takeoff_kg
    nm = mass_begin(acc, takeoff_kg)
    mass = mass_value(acc, nm)
    t = 0.0
    e = 0.0
    late = 0.0
    miss = 0
    prev = 0
    ok = True
    for pos in range(nv + 1):
        node = perm[pos] + 1 if pos < nv else 0
        top = top_level(
            power_kind,
            power_params,
            mass,
            levels_ms,
            max_takeoff_kg,
        )
        if top < 0:
            ok = False
            top = 0
        k = min(lvl[pos], top)
        used[pos] = k
        v = levels_ms[k]
        length = dist_m[prev, node]
        pw = power_at(power_kind, power_params, mass, v)
        t = t + length / v
        e = e + pw * length / v / 3600.0
        if node != 0:
            if t > deadline_s[node]:
                miss += 1
                late += min(1.0, (t - deadline_s[node]) / mean_deadline_s)
            if service_s[node] > 0:
                e = e + power_at(power_kind, power_params, mass, 0.0) * service_s[node] / 3600.0
            t = t + service_s[node]
            nm = mass_add(acc, nm, -payload_kg[node])
            mass = mass_value(acc, nm)
        prev = node
    return miss, late, e, ok
