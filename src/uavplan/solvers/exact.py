r"""Exact: label-setting dynamic programming over (visited set, last waypoint).

Why it works: the mass carried on a leg depends only on the set S of waypoints visited so
far (``m(S) = q_0 - sum_{i in S} payload_i``), not on their order. So the state of a partial
flight is (S, j) — visited set, current waypoint — plus the label (misses, time, energy)
it arrived with. Two labels at the same state compare directly: one no worse in all three
leads to completions no worse than any of the other's, so only Pareto-optimal labels are
kept.

Recurrence: the start label is (0, 0, 0) at the depot. For state (S, j), from every label
(m, t, e) at (S \ {j}, i) (or the depot when S = {j}) and every speed level v not dominated
at mass m(S \ {j}):

    t' = t + l_ij / v                      (arrival; a miss if t' > d_j)
    e' = e + P(m(S \ {j}), v) l_ij / v + P_hover(m(S \ {j})) s_j
    label at (S, j) = (m + [t' > d_j], t' + s_j, e')

Each label closes by flying home at the level of least energy; a closed label's objective
is (misses + n - |S|, n - |S|, energy), skipped waypoints counting as missed.

Pruning, all safe for optimality:

- energy: a label is dropped when ``e' + l_j0 * epm_min(m_lb(S))`` exceeds the budget, with
  ``epm_min`` the least energy per metre at the lightest mass any completion can reach
  (every remaining parcel dropped, no further pickup) — valid as power grows with mass and
  distances obey the triangle inequality;
- misses: waypoints that cannot be reached in time even directly at the top speed are
  missed in every completion; a label whose misses plus those exceeds the incumbent's misses
  is dropped (and with equal misses, no skips in the incumbent and no cheaper completion
  possible, too);
- speed levels: a level is never tried where a faster one costs no more energy per metre.

With a start state (:class:`uavplan.problem.Start`: a position S other than the depot D, a
start time, parcels carried, energy left) the same recurrence is exact, with the kernel
arrays of :func:`uavplan.solvers.base.arrays`: row 0 of the distance matrix holds the
distances from S, column 0 those to D, deadlines are shifted by the start time and the
start mass and budget are the start's. Each pruning argument still holds:

- the energy bound only uses distances *to D* (``l_j0 = |w_j D|``) and the real points'
  matrix between waypoints: every completion from w_j is a path w_j -> ... -> D through
  real points, at least ``|w_j D|`` long by the triangle inequality among them; S is only
  ever a first leg's origin, never on a completion;
- the lightest mass a completion can reach is still ``m(S) - parcels still to drop``: the
  carried parcels stay on board, which adds a constant, and power still grows with mass;
- the miss bound compares the time since the start with the shifted deadline, over a
  direct waypoint-to-waypoint distance (again the real points' triangle inequality);
- the "fly nowhere" label (energy 0 here) only wins when nothing that visits a waypoint
  fits, as any such plan skips fewer waypoints; :func:`uavplan.solvers.base.plan_from_levels`
  then evaluates it as the flight S -> D at the level of least energy, which validation
  guarantees is within the budget.

The incumbent comes from annealing. Sets are bitmasks enumerated in increasing order, so
every subset of S is finished before S. Memory is O(2^n n) for the state index plus the
labels stored; ``supports`` keeps it to n <= 20 (about 0.4 GB at n = 20).
"""

from __future__ import annotations

import time

from uavplan.problem import Problem
from uavplan.schedule import Plan
from uavplan.solvers import anneal
from uavplan.solvers._kernels import exact_kernel
from uavplan.solvers.base import arrays, plan_from_levels

name = "exact"
MAX_N = 20
STATUS = {
    0: "proven optimal",
    1: "proven optimal (the incumbent)",
    2: "stopped by the time limit",
    3: "stopped by the label limit",
}


def supports(problem: Problem) -> bool:
    """The DP's state index grows as 2^n n: up to n = 20."""
    return problem.n <= MAX_N


def solve(
    problem: Problem,
    *,
    time_limit_s: float = 10.0,
    seed: int = 0,
    incumbent: Plan | None = None,
    max_labels: int = 1 << 26,
    anneal_iterations: int = 1500,
) -> Plan:
    """Proven optimum over the speed levels, or the best found when a limit stops it.

    ``incumbent`` (a feasible plan) bounds the search; by default annealing provides one.
    """
    if not supports(problem):
        raise ValueError(f"exact: supports n <= {MAX_N} waypoints, got {problem.n}")
    t0 = time.perf_counter()
    inc = (
        incumbent
        if incumbent is not None
        else anneal.solve(
            problem, seed=seed, iterations=anneal_iterations, time_limit_s=time_limit_s / 4
        )
    )
    a = arrays(problem)
    remaining = max(time_limit_s - (time.perf_counter() - t0), 1e-3)
    status, order, nv, lvl, m, s, e, stored, created = exact_kernel(
        *a.args(), a.budget, inc.missed, len(inc.skipped), inc.energy_wh, remaining, max_labels
    )
    status = int(status)
    stats = {
        "status": STATUS[status],
        "labels_stored": int(stored),
        "labels_created": int(created),
        "incumbent": inc.method,
        "incumbent_missed": inc.missed,
    }
    proven = status in (0, 1)
    if status == 1 or (
        status in (2, 3) and m == inc.missed and s == len(inc.skipped) and e >= inc.energy_wh
    ):
        plan = inc
    else:
        plan = plan_from_levels(
            problem,
            a,
            order,
            nv,
            lvl,
            method=name,
            optimal=proven,
            stats=stats,
            claimed=(int(m), int(s), float(e)),
        )
    stats["wall_ms"] = (time.perf_counter() - t0) * 1e3
    return plan.with_meta(name, proven, stats)
