"""PyVRP baseline: prize-collecting TSP with hard deadlines at one constant speed.

Model (PyVRP, one vehicle, one depot): every waypoint is an optional client with a prize
and a hard time window ``[0, deadline]``, so a waypoint that would be late is left
unvisited; the vehicle's ``max_distance`` is the energy budget over the energy per metre at
the heaviest mass (minus the hover energy of all service times, so that it stays safe).
Distances are metres rounded up, durations deciseconds rounded up at the constant speed of
:func:`uavplan.bench.baselines.approximation`, deadlines deciseconds rounded down.

The prize of a waypoint is twice the largest distance plus one metre, so visiting any
waypoint that fits is always worth its detour. PyVRP's penalty manager caps its penalty
weights at ``PenaltyParams.max_penalty`` (100 000 by default); with prizes near that cap a
time-window violation can pay for itself and the search silently returns an infeasible
solution, so the cap is raised to ``PENALTY_FACTOR`` prizes and the result's feasibility is
checked (an infeasible best solution is reported in ``stats["model_feasible"]`` and its late
visits are dropped, as the model intends).

Search: PyVRP's iterated local search until the time limit or ``NO_IMPROVEMENT`` iterations
without improvement, seeded. The visited clients, in route order, are then judged by
:func:`uavplan.bench.baselines.plan_for_order`.
"""

from __future__ import annotations

import math
import time

from uavplan.bench import require
from uavplan.bench.baselines.common import approximation, plan_for_order
from uavplan.problem import Problem
from uavplan.schedule import Plan

name = "pyvrp"
library = "pyvrp"
"""The routing library it needs (in the ``bench`` extra)."""
TIME_SCALE = 10
"""Time units per second (deciseconds)."""
PENALTY_FACTOR = 1000
"""max_penalty = PENALTY_FACTOR x prize."""
NO_IMPROVEMENT = 5000
"""Stop after this many iterations without improvement."""


def solve(problem: Problem, *, time_limit_s: float = 1.0, seed: int = 0) -> Plan:
    """Plan ``problem`` with PyVRP within ``time_limit_s`` seconds, seeded by ``seed``."""
    pyvrp = require("pyvrp", "bench")
    stop = require("pyvrp.stop", "bench")
    t0 = time.perf_counter()
    ap = approximation(problem)
    dist = problem.distances_m
    wps = problem.waypoints
    n = problem.n
    prize = 2 * math.ceil(float(dist.max())) + 1
    hover_j = ap.hover_w * sum(w.service_s for w in wps)
    max_distance = max(0, math.floor((ap.budget_j - hover_j) / ap.j_per_m))

    m = pyvrp.Model()
    depot = m.add_depot(m.add_location(0, 0))
    clients = []
    for w in wps:
        loc = m.add_location(round(w.x_m), round(w.y_m))
        clients.append(
            m.add_client(
                loc,
                service_duration=math.ceil(w.service_s * TIME_SCALE),
                tw_late=math.floor(w.deadline_s * TIME_SCALE + 1e-9),
                prize=prize,
                required=False,
                name=w.id,
            )
        )
    m.add_vehicle_type(1, start_depot=depot, end_depot=depot, max_distance=max_distance)
    locs = m.locations
    for a in range(n + 1):
        for b in range(n + 1):
            if a != b:
                d = float(dist[a, b])
                m.add_edge(
                    locs[a],
                    locs[b],
                    distance=math.ceil(d),
                    duration=math.ceil(d / ap.speed_ms * TIME_SCALE),
                )
    params = pyvrp.SolveParams(
        penalty=pyvrp.PenaltyParams(max_penalty=float(PENALTY_FACTOR * prize))
    )
    criterion = stop.MultipleCriteria(
        [stop.MaxRuntime(max(time_limit_s, 1e-3)), stop.NoImprovement(NO_IMPROVEMENT)]
    )
    result = m.solve(criterion, seed=seed, display=False, params=params)
    best = result.best
    feasible = bool(best.is_feasible())
    order: list[int] = []
    routes = best.routes()
    if routes:
        route = routes[0]
        visits = [int(act.idx) for act in route if act.is_client()]  # client indices
        if feasible:
            order = visits
        else:
            order = _on_time_prefix(problem, visits, ap.speed_ms)
    stats: dict[str, object] = {
        "speed_ms": ap.speed_ms,
        "model_feasible": feasible,
        "iterations": int(result.num_iterations),
    }
    plan = plan_for_order(problem, order, name, stats)
    plan.stats["wall_ms"] = (time.perf_counter() - t0) * 1e3
    return plan


def _on_time_prefix(problem: Problem, visits: list[int], speed_ms: float) -> list[int]:
    """The visits of an infeasible PyVRP route that are on time at ``speed_ms``, in order
    (a late waypoint is an unvisited one in this model)."""
    t, prev, kept = 0.0, 0, []
    for i in visits:
        arrive = t + float(problem.distances_m[prev, i + 1]) / speed_ms
        if arrive <= problem.waypoints[i].deadline_s:
            kept.append(i)
            t, prev = arrive + problem.waypoints[i].service_s, i + 1
    return kept
