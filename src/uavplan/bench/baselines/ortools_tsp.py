"""OR-Tools baseline: the instance as a TSP at one constant speed, counting late waypoints.

Model (Google OR-Tools routing, one vehicle, node 0 the depot):

- every waypoint i becomes two nodes, an on-time copy whose arrival time is capped by the
  deadline (a hard time window) and a late copy without a window; a disjunction lets at most
  one of the two be visited, and visiting neither costs ``SKIP_PENALTY``;
- arcs cost their length in metres, plus ``LATE_PENALTY`` for entering a late copy, so the
  search minimizes late waypoints first, then skipped ones (a skip is a miss and a skip),
  then distance;
- arc times are ``distance / v`` at the constant speed of
  :func:`uavplan.bench.baselines.approximation` plus the service time at the arc's start,
  in deciseconds rounded up; deadlines are rounded down (so "on time" stays on time);
- an energy dimension charges every arc its length times the energy per metre at the
  heaviest mass, plus hover at that mass for service, in joules rounded up, within the
  budget: the routing library cannot see that the drone gets lighter, so this keeps its
  plans safe.

Search: path-cheapest-arc first solution, then guided local search until the time limit.
The route (both copies, in flight order) is then judged by
:func:`uavplan.bench.baselines.plan_for_order`.
"""

from __future__ import annotations

import math
import time

from uavplan.bench import require
from uavplan.bench.baselines.common import approximation, plan_for_order
from uavplan.problem import Problem
from uavplan.schedule import Plan

name = "ortools"
library = "ortools"
"""The routing library it needs (in the ``bench`` extra)."""
TIME_SCALE = 10
"""Time units per second in the routing model (deciseconds)."""
LATE_PENALTY = 10_000_000
"""Cost of one late waypoint (in metre-equivalents): far above any tour length."""
SKIP_PENALTY = 2 * LATE_PENALTY
"""Cost of leaving a waypoint out (a miss and a skip)."""
HORIZON = 10**9


def solve(problem: Problem, *, time_limit_s: float = 1.0, seed: int = 0) -> Plan:
    """Plan ``problem`` with OR-Tools within ``time_limit_s`` seconds (``seed`` unused: the
    routing solver has no seed)."""
    pywrapcp = require("ortools.constraint_solver.pywrapcp", "bench")
    enums = require("ortools.constraint_solver.routing_enums_pb2", "bench")
    t0 = time.perf_counter()
    ap = approximation(problem)
    n = problem.n
    dist = problem.distances_m
    wps = problem.waypoints

    def wp_of(node: int) -> int:
        """Waypoint index of a routing node (1..n on-time copies, n+1..2n late copies)."""
        return (node - 1) % n

    def dnode(node: int) -> int:
        """Row of the distance matrix (0 the depot)."""
        return 0 if node == 0 else wp_of(node) + 1

    nodes = 2 * n + 1
    arc_m: list[list[int]] = [
        [math.ceil(dist[dnode(a), dnode(b)]) for b in range(nodes)] for a in range(nodes)
    ]
    service = [0.0] + [wps[wp_of(k)].service_s for k in range(1, nodes)]
    arc_t: list[list[int]] = [
        [
            math.ceil((dist[dnode(a), dnode(b)] / ap.speed_ms + service[a]) * TIME_SCALE)
            for b in range(nodes)
        ]
        for a in range(nodes)
    ]
    arc_e: list[list[int]] = [
        [
            math.ceil(dist[dnode(a), dnode(b)] * ap.j_per_m + ap.hover_w * service[a])
            for b in range(nodes)
        ]
        for a in range(nodes)
    ]
    manager = pywrapcp.RoutingIndexManager(nodes, 1, 0)
    routing = pywrapcp.RoutingModel(manager)

    def cost_cb(i: int, j: int) -> int:
        a, b = int(manager.IndexToNode(i)), int(manager.IndexToNode(j))
        return arc_m[a][b] + (LATE_PENALTY if b > n else 0)

    def time_cb(i: int, j: int) -> int:
        return arc_t[int(manager.IndexToNode(i))][int(manager.IndexToNode(j))]

    def energy_cb(i: int, j: int) -> int:
        return arc_e[int(manager.IndexToNode(i))][int(manager.IndexToNode(j))]

    routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitCallback(cost_cb))
    routing.AddDimension(routing.RegisterTransitCallback(time_cb), 0, HORIZON, True, "time")
    budget = math.floor(ap.budget_j)
    routing.AddDimension(routing.RegisterTransitCallback(energy_cb), 0, budget, True, "energy")
    tdim = routing.GetDimensionOrDie("time")
    for i, w in enumerate(wps):
        on, late = i + 1, i + 1 + n
        tdim.CumulVar(manager.NodeToIndex(on)).SetRange(
            0, math.floor(w.deadline_s * TIME_SCALE + 1e-9)
        )
        routing.AddDisjunction(
            [manager.NodeToIndex(on), manager.NodeToIndex(late)], SKIP_PENALTY, 1
        )
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = enums.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = enums.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(max(1, int(time_limit_s * 1000)))
    solution = routing.SolveWithParameters(params)
    order: list[int] = []
    late_count = 0
    if solution is not None:
        idx = routing.Start(0)
        while not routing.IsEnd(idx):
            node = manager.IndexToNode(idx)
            if node != 0:
                order.append(wp_of(node))
                late_count += node > n
            idx = solution.Value(routing.NextVar(idx))
    stats: dict[str, object] = {
        "speed_ms": ap.speed_ms,
        "model_late": late_count,
        "model_found": solution is not None,
        "solver_ms": (time.perf_counter() - t0) * 1e3,
    }
    plan = plan_for_order(problem, order, name, stats)
    plan.stats["wall_ms"] = (time.perf_counter() - t0) * 1e3
    return plan
