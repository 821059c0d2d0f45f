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
- speed levels: a level is never tried where a faster one costs no more energy per metre
  (cruise timing only, see below).

Under ``flight`` timing (:mod:`uavplan.solvers._kernels.legs`) the recurrence is the same with
the flight model's figures, added in the evaluator's order: the start label is the end of
the take-off (its time and energy); a leg of length l at level v arrives ``arrival_s(l, v)``
after its departure (the deadline check) and the next departure is ``leg_s(l, v)`` plus the
stop's hold later; its energy is ``leg_energy(m(S \ {j}), l, v)`` and the stop's the hold at
the mass after the release; a closed label adds the way home (the level of least energy of
that leg, which is no longer the level of least energy per metre) and then the landing. A
leg's time still depends only on (l, v) and its energy only on (m, l, v), so dominance holds.
The bounds change so that they assume nothing of the flight functions (which are not
proportional to l, and not even monotone in l by a few mJ near 0 m):

- energy: the bound home from waypoint j is the least, over the direct leg home and every
  path home through other waypoints, of the legs' cheapest levels at the lightest mass any
  flight reaches (power grows with mass), plus the landing at that mass, lowered by a
  relative 1e-9 (a shortest path: a completion is such a path, at masses no lighter);
- misses: the soonest arrival at a waypoint q from j is the least, over the direct leg and
  every path through other waypoints, of the legs' least ready times and holds and the last
  leg's least arrival, at any level (a completion reaching q is such a path);
- speed levels: no level is left out by energy per metre (every allowed level is tried).

The incumbent is greedy's plan (n <= 7), or the plan of an ils search from it
(:func:`incumbent_evaluations`: 20 n^2 evaluations up to n = 15, a fifth of ils's default
budget up to n = 20, all of it past); any incumbent gives a proven optimum, a tighter one
prunes more. When the DP finds nothing strictly better, the incumbent is returned, and
otherwise the DP's own first optimum; two optima differ only when their energies lie within
the tie slack (on the paper suite and the scaling suite to n = 20 the plans are the same
bit for bit as with greedy's or annealing's incumbent).
Sets are bitmasks handled layer by layer, by size, so
every subset of S is finished before S, and only two layers are held at a time: the
predecessors' label index and carried mass, and the current layer's index, mass, way home
and bound, built when the layer starts and counted against the time limit. Only the two
layers' labels are kept whole (17 bytes each); every label stored leaves a 6-byte trail
entry to trace the best plan back. A layer of size k holds, per set, where its labels
start and how many there are for each of its k members (the last waypoint; 8 bytes each)
and 32 bytes of mass, way home and bound, so memory is about ``2 C(n, n/2) (4 n + 32)``
bytes for the layers (about 40 MB at n = 20, whatever the number of speed levels), plus 6
bytes per label stored and 17 per label of the two live layers; ``max_labels`` (default 8.4
million) caps the labels stored, so at most about 40 + 8.4e6 x 23 B = 235 MB above the
interpreter's own (measured figures in docs/performance.md). The layered kernel takes
n <= 20.

Which kernel runs: ``layered`` under flight timing, ``bounded`` under cruise timing
(:func:`default_kernel`), up to n = 40 (:func:`supports`; ``auto``
gives exact n <= 20 and runs ils past it). Both return the same plan bit for bit, so the
choice changes only the time and the memory. From n = 16 (:data:`CHUNKED_MIN_N`) the
bounded kernel's layers are run from Python and every large one is grown in parts of
consecutive visited sets on threads (:mod:`uavplan.solvers.exact_chunks`, which argues why
the plan stays the same); the parts are the same for any number of threads, so the plan,
the labels and every figure but the time are too.

The ``bounded`` kernel (:mod:`uavplan.solvers._kernels.exact_bounded`) runs the same recurrence in
the same order (visited sets by size, then by bitmask; within a set, last waypoints in
increasing order; a plan replaces the best only when strictly better) but keeps only the
visited sets that hold a label, as a sorted list of states, and drops every candidate label
(misses m, time t, energy e at state (S, j), U the unvisited waypoints) whose completions
cannot be strictly better than the best plan so far, by these lower bounds on any
completion's objective (misses M, skips K, energy E):

- further stops: a completion making k further stops is a path j -> q_1 -> ... -> q_k -> D
  through distinct waypoints of U; ``c(k)``, the largest of the bounds below on its energy
  (legs and service hovers), is non-decreasing in k, at most ``V`` further stops fit, V the
  largest count with ``e + c(V) <= budget``, and ``K >= |U| - V``. Every bound is lowered
  by a relative 1e-9 so that rounding never cuts a plan the evaluator accepts.

  Masses: each stop q is entered, and q's service hovered, with q's parcel still on board
  (a delivery drops it at q; a pickup's is not yet taken), so at a mass of at least the
  lightest reachable one plus q's payload if a delivery; power grows with mass and a
  heavier mass allows no more levels, so a metre of that leg costs at least ``epm_q``, the
  least energy per metre at that mass, and the hover at least ``h_q`` (hover power there
  times s_q); every metre costs at least ``epm_min`` (lightest reachable mass).

  Lengths: each stop q is entered from j or another waypoint of U, so by a leg at least
  ``in_q = min_{r in U + j, r != q} l_rq`` long; the last leg home is at least
  ``min_{r in U} l_r0``. The path's k + 1 legs join distinct nodes of U + {j, D}: they form
  a forest in the complete graph over those nodes (an edge weighing the shorter of its two
  legs; to D the leg into D), and by the graphic matroid's greedy property (Kruskal's
  algorithm) the k + 1 shortest edges of that graph's minimum spanning tree are the
  lightest forest of k + 1 edges; likewise its k - 1 legs from one stop to the next weigh at
  least the k - 1 shortest edges of the spanning tree over U + {j}, to which the first leg adds
  at least ``min_{q in U} l_jq`` and the last the way home above; and it is at least
  ``l_jq + l_q0`` long for its farthest stop q, so at least the k-th least of these over U.
  With every waypoint of U visited (k = |U|) it is a spanning tree of U + {j, D} in which j
  and D have degree 1 and the rest 2, so with any node penalties pi (Held and Karp; the
  kernel tunes them once, by subgradient steps, for the whole set) it is at least the
  minimum spanning tree under the weights ``w_uv + pi_u + pi_v`` less
  ``2 sum_{U + j} pi + pi_D - pi_j`` (call it ``H``). With s = 1 or 2 of U skipped
  (k = |U| - s), the path is such a tree over the nodes but the skipped set Q; each q of Q
  has among its s cheapest penalized edges (to D, j or U) one into that tree (at most s - 1
  lead to the rest of Q), and adding them spans every node, so the penalized tree over
  U + {j, D} weighs at most the one without Q plus those edges: the path is at least
  ``H - sum_{q in Q} (e_s(q) - 2 pi_q)``, e_s(q) the s-th cheapest penalized edge of q,
  hence at least H less the s largest of these over U; each such bound is taken no larger
  than the one with a skip fewer (so ``L`` stays non-decreasing in k, as the stop count
  needs). ``L(k)`` is the largest of these lengths.

  Carried mass: a delivery q of U still on board at j is carried at least ``l_jq`` (to its
  stop, by the triangle inequality) or, if skipped, the whole way; and the i-th further
  stop is at least ``f_i`` along the path (the largest of: the i shortest edges of the
  spanning tree over U + {j}, ``min_q l_jq`` plus its i - 1 shortest, and the i-th least
  ``l_jq``), so at a distance x at most ``#{i: f_i <= x}`` stops are behind and the rest are
  still to come, each with its parcel if a delivery. At x the mass is thus at least the
  lightest reachable mass plus the payloads of U's deliveries with ``l_jq > x`` plus the
  least payloads of as many more of U as are still to come beyond those (pickups count 0);
  a step function of x whose rate, the least energy per metre at that mass, is read from a
  table over a grid of masses at the grid mass just below (lower, as the rate grows with
  mass), and the legs cost at least its integral over [0, L(k)].

  So ``c(k)`` is the largest of: the k least ``in_q epm_q + h_q`` plus the way home at
  ``epm_min``; ``L(k) epm_min`` plus the k least surcharges ``in_q (epm_q - epm_min) + h_q``;
  and the carried-mass integral over [0, L(k)] plus the k least ``h_q``. U + {j} is the set
  of waypoints unvisited before j, so ``in_q`` and the spanning trees are computed once for
  every state grown from one visited set;
- misses: a waypoint met by a completion is visited, so at most V are met; and the met ones,
  in visiting order, form a one-machine schedule with deadlines d_q and job lengths
  ``p_q = min(l_jq / v_top, min_{r in U, r != q} (s_r + l_rq / v_top))`` (the least time
  between the previous arrival, or the label's time t, and the arrival at q: triangle
  inequality, no speed above the top level), starting at t; a waypoint whose direct flight
  from j at the top speed is already late is never met. Moore and Hodgson's rule gives the
  most jobs such a schedule can meet. And by pairs: two waypoints a, b of U met by one
  completion are met in some order, say a first, so it leaves j at t, reaches a no sooner
  than ``t + l_ja / v_top`` and b no sooner than that plus ``s_a + l_ab / v_top`` (stops
  between them or slower legs only arrive later: triangle inequality, services >= 0). When
  t is past the latest departure from j that meets both in either order (computed once per
  problem for every j, a, b; 1e-6 s of slack against rounding), a and b conflict; likewise
  three waypoints at most 8 places apart in the order by deadline conflict when t is past
  the latest departure meeting all three in any of the six orders. Of a set of disjoint
  conflicting pairs and triples (pairs first, then triples of the others, each taken
  greedily by deadline) each holds a miss, so at most the waypoints whose direct flight is
  still on time, less the pairs and triples, are met. A label no later than another of the
  same state meets every deadline the later one meets by flying the same route, so each
  label's count is also taken no larger than that of every label of its state with no
  later time (which makes it non-decreasing in t, whatever the greedy choices). So
  ``M >= m + |U| - min(V, Moore and Hodgson's count, that count)``;
- energy: ``E >= e + l_j0 epm_min`` (flying home at once is the shortest completion); and
  when the bounds leave M and K no larger than the best's (M = the best's misses, K = the
  best's skips), a completion as good skips exactly the best's skips, so it makes
  ``k = |U| - K`` stops and ``E >= e + c(k)`` (k > 0);
- a candidate is dropped when no objective with M, K and E above these bounds is strictly
  better than the best: M above the best's misses, or equal and K above the best's skips, or
  both equal and E at least the best's energy less the tie slack.

Every bound grows with m, t and e, so a label dominated by a dropped one is dropped too; the
dropped labels' completions (including flying home at once) never replace the best, so every
label the layered kernel's best plan is traced through is kept, the best plan is replaced at
the same moments and the returned plan is the same bit for bit (the kernels store different
numbers of labels). Every rule of the layered kernel is among these (the miss bound is at
least its unreachable-waypoint count; with no skip in the best, its energy rule is the K = 0
case, and each ``c(k)`` is at least the sum of k shortest legs into a stop and the way home at
``epm_min``), so it keeps no label the layered kernel drops.

With a start state (:class:`uavplan.problem.Start`: a position X other than the depot D, a
start time, parcels carried, energy left) the same recurrence is exact, with the kernel
arrays of :func:`uavplan.solvers.base.arrays`: row 0 of the distance matrix holds the
distances from X, column 0 those to D, deadlines are shifted by the start time and the
start mass and budget are the start's. Each pruning argument still holds:

- the energy bound only uses distances *to D* (``l_j0 = |w_j D|``) and the real points'
  matrix between waypoints: every completion from w_j is a path w_j -> ... -> D through
  real points, at least ``|w_j D|`` long by the triangle inequality among them; X is only
  ever a first leg's origin, never on a completion;
- the lightest mass a completion can reach is still ``m(S) - parcels still to drop``: the
  carried parcels stay on board, which adds a constant, and power still grows with mass;
- the miss bound compares the time since the start with the shifted deadline, over a
  direct waypoint-to-waypoint distance (again the real points' triangle inequality);
- the "fly nowhere" label (energy 0 in the kernel) only wins when nothing that visits a
  waypoint fits, as any such plan skips fewer waypoints;
  :func:`uavplan.solvers.base.plan_from_levels` then evaluates it as the flight X -> D at the
  level of least energy, which validation guarantees is within the budget.
"""

from __future__ import annotations

import time
from numbers import Integral
from typing import TypedDict

import numpy as np

from uavplan.errors import OptionError
from uavplan.problem import Problem
from uavplan.schedule import Plan
from uavplan.solvers import greedy, ils
from uavplan.solvers._kernels.common import KernelProblem
from uavplan.solvers._kernels.exact import (
    IMPROVED,
    INCUMBENT_OPTIMAL,
    STOPPED_BY_LABELS,
    STOPPED_BY_TIME,
    exact_kernel,
)
from uavplan.solvers._kernels.exact_bounded import exact_bounded_kernel
from uavplan.solvers._kernels.greedy import greedy_kernel
from uavplan.solvers.base import (
    LABEL_LIMIT,
    OPTIMAL,
    TIME_LIMIT,
    Guarantee,
    arrays,
    labelled,
    plan_from_levels,
)
from uavplan.solvers.exact_chunks import MIN_N as CHUNKED_MIN_N
from uavplan.solvers.exact_chunks import default_threads, solve_in_chunks

name = "exact"
guarantee: Guarantee = "optimal"
reference = False
MAX_N = 20
"""Largest n the ``layered`` kernel takes (its layers grow as C(n, n/2) n), so the largest
under flight timing, and the largest ``auto`` gives exact (past it ``auto`` runs ils)."""
MAX_N_BOUNDED = 40
"""Largest n the ``bounded`` kernel takes (its sets are 64-bit bitmasks; its memory follows
the labels it stores, at most ``max_labels``): the largest under cruise timing."""
GREEDY_INCUMBENT_MAX_N = 7
"""Up to this n the default incumbent is greedy's plan (a tenth of a millisecond; the DP
proves the optimum in about as long as a search would take to improve the bound); past it
the plan of an ils search from it with :func:`incumbent_evaluations`, reproducible from the
seed (docs/performance.md)."""
SMALL_PER_N2 = 20
"""Up to n = 15 the incumbent's ils search makes ``SMALL_PER_N2 n^2`` evaluations (2,000 at
n = 10, a quarter of a millisecond of search), :func:`incumbent_evaluations`."""
SMALL_MAX_N = 15
"""Largest n of the small search budget (:data:`SMALL_PER_N2`)."""
INCUMBENT_SHARE = 5
"""From n = 16 to :data:`MAX_N` the incumbent's ils search gets ``1 / INCUMBENT_SHARE`` of
ils's default evaluation budget (:func:`incumbent_evaluations`)."""


def incumbent_evaluations(n: int) -> int:
    """ils's evaluation budget for exact's default incumbent at ``n`` waypoints (0: greedy's
    plan itself): none up to :data:`GREEDY_INCUMBENT_MAX_N`; ``20 n^2`` up to n = 15 (the
    DP's time falls with the incumbent's misses, and on the paper suite 2,000 evaluations at
    n = 10 give the optimum's misses on 16 of 18 instances, against 5 from greedy alone); a
    fifth of ils's default (:func:`uavplan.solvers.ils.default_evaluations`; 300,000 at
    n = 20, about 0.08 s) up to :data:`MAX_N`, all of it past. At n <= 20 the DP takes well
    under a second from either plan, and the full search would be a third to a half of
    exact's time (on the scaling suite and on a second one generated with ``--seed 7``, the
    fifth gives the same plans and the DP the same or nearly the same labels); past 20 the
    DP's time grows fast with the incumbent's misses, and the whole budget pays for itself
    (at n = 25 a fifth made one scaling instance three times slower)."""
    if n <= GREEDY_INCUMBENT_MAX_N:
        return 0
    if n <= SMALL_MAX_N:
        return SMALL_PER_N2 * n * n
    budget = ils.default_evaluations(n)
    return budget // INCUMBENT_SHARE if n <= MAX_N else budget


MAX_LABELS = 1 << 23
"""Default cap on the labels stored (8.4 million), which bounds the memory (see above)."""
STATUS = {
    IMPROVED: OPTIMAL,
    INCUMBENT_OPTIMAL: OPTIMAL,
    STOPPED_BY_TIME: TIME_LIMIT,
    STOPPED_BY_LABELS: LABEL_LIMIT,
}
"""Kernel status -> ``stats["status"]``."""
DETAIL = {
    IMPROVED: "proven optimal",
    INCUMBENT_OPTIMAL: "proven optimal (the incumbent)",
    STOPPED_BY_TIME: "stopped by the time limit",
    STOPPED_BY_LABELS: "stopped by the label limit",
}
"""Kernel status -> ``stats["detail"]``."""
KERNELS = ("layered", "bounded")
"""The DP's kernels, which return the same plan bit for bit: ``layered`` tabulates every
visited set of a layer; ``bounded`` keeps only the sets holding a label and bounds each
candidate's completion (see the module docstring)."""


class ExactStats(TypedDict):
    """``plan.stats`` of exact: status and its detail, labels stored and created, the
    incumbent's method and misses, wall time (ms)."""

    status: str
    detail: str
    labels_stored: int
    labels_created: int
    incumbent: str
    incumbent_missed: int
    kernel: str
    threads: int
    wall_ms: float


def supports(problem: Problem) -> bool:
    """Up to :data:`MAX_N_BOUNDED` waypoints under cruise timing (the ``bounded`` kernel),
    :data:`MAX_N` under flight timing."""
    return problem.n <= (MAX_N_BOUNDED if problem.timing == "cruise" else MAX_N)


def default_kernel(problem: Problem) -> str:
    """The kernel :func:`solve` runs unless told: ``bounded`` under cruise timing (it stores
    a tenth to a twentieth of the layered kernel's labels; at n = 10 it takes half the
    layered kernel's time, at n = 20 a third), ``layered`` under flight timing."""
    return "bounded" if problem.timing == "cruise" else "layered"


def default_incumbent(
    problem: Problem, a: KernelProblem, *, seed: int, time_limit_s: float
) -> Plan:
    """exact's incumbent unless one is given: greedy's plan, improved by an ils search of
    :func:`incumbent_evaluations` from it (past :data:`GREEDY_INCUMBENT_MAX_N` waypoints),
    the kernels run directly on ``a`` (no plan is built for the start). ``time_limit_s``
    (s) guards the search as in :func:`uavplan.solvers.ils.solve`."""
    t0 = time.perf_counter()
    order, nv, lvl, m, s, e, _, _ = greedy_kernel(a, time_limit_s / 2)
    method = greedy.name
    budget = incumbent_evaluations(problem.n)
    if budget > 0:
        remaining = max(time_limit_s - (time.perf_counter() - t0), 1e-3)
        found = ils.search_from(
            a, [int(i) for i in order[:nv]], lvl, evaluations=budget, seed=seed,
            time_limit_s=remaining,
        )  # fmt: skip
        if np.isfinite(found[5]):  # the search starts from greedy's plan: never worse
            order, nv, lvl, m, s, e = found[:6]
            method = ils.name
    return plan_from_levels(
        problem, a, order, nv, lvl, method=method, optimal=False, stats={},
        claimed=(int(m), int(s), float(e)),
    )  # fmt: skip


def solve(
    problem: Problem,
    *,
    time_limit_s: float = 10.0,
    seed: int = 0,
    incumbent: Plan | None = None,
    max_labels: int = MAX_LABELS,
    kernel: str | None = None,
    threads: int | None = None,
) -> Plan:
    """Proven optimum over the speed levels, or the best found when a limit stops it.

    ``incumbent`` (a feasible plan) bounds the search; by default :func:`default_incumbent`
    (greedy's plan, then ils's search from it past :data:`GREEDY_INCUMBENT_MAX_N`
    waypoints); when the DP finds nothing strictly better the incumbent is returned.
    ``kernel`` picks the DP's kernel (:data:`KERNELS`; both return the same plan; by
    default :func:`default_kernel`). From :data:`CHUNKED_MIN_N` waypoints the bounded
    kernel grows its large layers in parts on ``threads`` threads (by default the
    processors this process may use, at most 8;
    :func:`~uavplan.solvers.exact_chunks.solve_in_chunks`): the plan and the labels are
    the same for any number of threads.
    """
    if kernel is None:
        kernel = default_kernel(problem)
    if kernel not in KERNELS:
        raise ValueError(f"kernel: unknown {kernel!r} (known: {', '.join(KERNELS)})")
    if kernel == "bounded" and problem.timing != "cruise":
        raise OptionError(
            "kernel: 'bounded' bounds legs by l / V: use 'layered' under flight timing"
        )
    top = MAX_N if kernel == "layered" else MAX_N_BOUNDED
    if problem.n > top:
        raise ValueError(
            f"exact: supports n <= {top} waypoints with the {kernel} kernel"
            f" ({problem.timing} timing), got {problem.n}"
        )
    if not 1 <= max_labels < 2**31 - 1:
        raise ValueError(f"max_labels: must be in [1, 2^31 - 1), got {max_labels}")
    if threads is None:
        threads = default_threads()
    elif isinstance(threads, bool) or not isinstance(threads, Integral) or not 1 <= threads <= 64:
        raise OptionError(f"threads: must be an integer in [1, 64], got {threads!r}")
    threads = int(threads)
    chunked = kernel == "bounded" and problem.n >= CHUNKED_MIN_N
    t0 = time.perf_counter()
    a = arrays(problem)
    if incumbent is not None:
        inc = incumbent
    else:
        inc = default_incumbent(problem, a, seed=seed, time_limit_s=time_limit_s / 2)
    remaining = max(time_limit_s - (time.perf_counter() - t0), 1e-3)
    bound = (inc.missed, len(inc.skipped), inc.energy_wh, remaining, max_labels)
    if kernel == "layered":
        status, order, nv, lvl, m, s, e, stored, created = exact_kernel(a, *bound)
    elif chunked:
        status, order, nv, lvl, m, s, e, stored, created = solve_in_chunks(
            a[:10], bound, threads=threads
        )
    else:
        status, order, nv, lvl, m, s, e, stored, created = exact_bounded_kernel(*a[:10], *bound)
    status = int(status)
    stats: ExactStats = {
        "status": STATUS[status],
        "detail": DETAIL[status],
        "labels_stored": int(stored),
        "labels_created": int(created),
        "incumbent": inc.method,
        "incumbent_missed": inc.missed,
        "kernel": kernel,
        "threads": threads if chunked else 1,
        "wall_ms": 0.0,
    }
    proven = status in (IMPROVED, INCUMBENT_OPTIMAL)
    if status == INCUMBENT_OPTIMAL or (
        status in (STOPPED_BY_TIME, STOPPED_BY_LABELS)
        and m == inc.missed
        and s == len(inc.skipped)
        and e >= inc.energy_wh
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
    return labelled(plan, name, optimal=proven, stats=stats)
