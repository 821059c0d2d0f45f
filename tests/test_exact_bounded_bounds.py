"""The bounded exact kernel's completion bounds are lower bounds: no completion of a state
costs less than the bound of its number of stops, and none meets more waypoints on time
than the miss bound allows."""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from uavplan.bench.generate import random_instance
from uavplan.carried_mass import TERMS, set_mass
from uavplan.power.kernel import power_at
from uavplan.problem import problem_from_dict
from uavplan.solvers._kernels.common import KernelProblem, power_row
from uavplan.solvers._kernels.exact_bounded import problem_bounds
from uavplan.solvers._kernels.exact_bounded_tables import (
    IDS_ROW,
    PAIR_SLACK_S,
    SCRATCH_ROWS,
    SKIP_BOUNDS,
    SKIP_ROW,
    TRIPLE_WINDOW,
    bounded_candidates,
    conflict_reach,
    group_bounds,
    on_time_most,
    pair_times,
    set_tables,
    state_bounds,
    triple_times,
)
from uavplan.solvers._kernels.labels import NCOL, NODE, E, M, T
from uavplan.solvers.base import arrays


def instance(n: int, seed: int, variant: int) -> dict[str, object]:
    """A random instance; variant 1 adds service times, 2 also turns some stops into
    pickups."""
    doc = random_instance(n, seed)
    for i, wp in enumerate(doc["waypoints"]):
        if variant >= 1:
            wp["service_s"] = 4.0 + 3.0 * (i % 5)
        if variant >= 2 and i % 3 == 1:
            wp["payload_kg"] = -wp["payload_kg"]
    return doc


def completion_wh(a: KernelProblem, s: int, node: int, stops: list[int]) -> float:
    """Least energy (Wh) of flying from waypoint ``node`` with ``s`` visited through the
    waypoint nodes ``stops`` and home: each leg at its cheapest level at the mass it is
    flown with, each service hovered with the parcel still on board."""
    kind, p, dist, pay, _, sv, levels, mtom, m0, _ = a[:10]
    acc = np.zeros(TERMS)
    row = np.empty(levels.size)
    total = 0.0
    here = node
    for q in [*stops, 0]:
        mass = set_mass(m0, pay, s, acc)
        k = power_row(kind, p, mass, levels, mtom, row, False)
        total += row[k] * dist[here, q] / levels[k] / 3600.0
        if q > 0:
            total += power_at(kind, p, mass, 0.0) * sv[q] / 3600.0
            s |= 1 << (q - 1)
        here = q
    return total


def drawn_states(test: Callable[..., None]) -> Callable[..., None]:
    """The draws of a test over :func:`drawn_state`: 60 instances of 3 to 9 waypoints."""
    return given(
        n=st.integers(3, 9),
        seed=st.integers(0, 10_000),
        variant=st.integers(0, 2),
        data=st.data(),
    )(settings(max_examples=60, deadline=None)(test))


def drawn_state(
    n: int, seed: int, variant: int, data: st.DataObject
) -> tuple[KernelProblem, float, int, int, NDArray[np.float64], int, list[int]]:
    """A random instance and a drawn state of it (visited set ``s``, at waypoint ``node``)
    with the kernel's completion data for it (``scratch``, :func:`state_bounds`): the kernel
    arrays, the top speed (m/s), ``s``, ``node``, ``scratch``, the number of unvisited
    waypoints and their nodes."""
    a = arrays(problem_from_dict(instance(n, seed, variant)))
    kind, p, dist, pay, dl, sv, levels, mtom, m0, _ = a[:10]
    fixed = problem_bounds(kind, p, dist, pay, dl, sv, levels, mtom, m0)
    visited = data.draw(st.lists(st.integers(1, n), min_size=1, max_size=n - 1, unique=True))
    sp = 0
    for q in visited[:-1]:
        sp |= 1 << (q - 1)
    node = visited[-1]
    s = sp | (1 << (node - 1))
    scratch = np.zeros((SCRATCH_ROWS, 2 * n + 4))
    group_bounds(sp, dist, sv, fixed[1], fixed[9], fixed[10], scratch)
    _, drops, have_pickups, lb_epm_all = fixed[1], fixed[2], fixed[3], fixed[4]
    tab = set_tables(
        kind, p, pay, levels, mtom, m0, s, drops, have_pickups, lb_epm_all, fixed[8][0],
        np.zeros(TERMS), np.empty(levels.size),
    )  # fmt: skip
    nu = state_bounds(s, node, dist, pay, dl, sv, fixed, (tab[3], tab[4], tab[5]), scratch)
    left = [q for q in range(1, n + 1) if not (s >> (q - 1)) & 1]
    return a, fixed[1], s, node, scratch, nu, left


@drawn_states
def test_energy_bound_is_below_every_completion(
    n: int, seed: int, variant: int, data: st.DataObject
) -> None:
    a, _, s, node, scratch, nu, left = drawn_state(n, seed, variant, data)
    assert nu == len(left)
    for _ in range(4):
        stops = data.draw(st.permutations(left))[: data.draw(st.integers(1, max(nu, 1)))]
        if not stops:
            continue
        bound = scratch[3, len(stops)]
        assert bound <= completion_wh(a, s, node, stops) + 1e-12


def path_m(a: KernelProblem, node: int, stops: tuple[int, ...]) -> float:
    """Length (m) of the flight from waypoint ``node`` through the waypoint nodes ``stops``
    and home."""
    dist = a[2]
    total = 0.0
    here = node
    for q in [*stops, 0]:
        total += dist[here, q]
        here = q
    return total


@drawn_states
def test_skip_length_bound_is_below_every_completion_that_skips_as_many(
    n: int, seed: int, variant: int, data: st.DataObject
) -> None:
    # the penalized tree's bound less the skipped waypoints' edges is at most the length of
    # every completion that makes that many stops: all of them when few waypoints are left
    a, _, s, node, scratch, nu, left = drawn_state(n, seed, variant, data)
    lengths = scratch[SKIP_ROW + SKIP_BOUNDS]
    for k in range(1, min(SKIP_BOUNDS, nu - 1) + 1):
        stops = nu - k
        if nu <= 7:
            shortest = min(path_m(a, node, o) for o in itertools.permutations(left, stops))
        else:
            shortest = min(
                path_m(a, node, tuple(data.draw(st.permutations(left))[:stops])) for _ in range(4)
            )
        assert lengths[stops] <= shortest * (1 + 1e-12)
        # and the energy bound of that many stops is at most the cheapest such completion
        if nu <= 7:
            cheapest = min(
                completion_wh(a, s, node, list(o)) for o in itertools.permutations(left, stops)
            )
            assert scratch[3, stops] <= cheapest + 1e-12


def met_at_top_speed(a: KernelProblem, t: float, node: int, stops: list[int], vtop: float) -> int:
    """Deadlines met by flying from waypoint ``node`` at time ``t`` (s, its service done)
    through the waypoint nodes ``stops`` at the top speed ``vtop`` (m/s), the soonest any
    level arrives, hovering each stop's service."""
    dist, dl, sv = a[2], a[4], a[5]
    met = 0
    here = node
    for q in stops:
        t += dist[here, q] / vtop
        met += t <= dl[q]
        t += sv[q]
        here = q
    return met


def assert_no_completion_meets_more(
    a: KernelProblem,
    t: float,
    node: int,
    left: list[int],
    vtop: float,
    reach: int,
    data: st.DataObject,
) -> None:
    """No completion from waypoint ``node`` at time ``t`` (s) through the unvisited ``left``
    meets more than ``reach`` deadlines: every order of every subset when few are left,
    and a few drawn ones."""
    nu = len(left)
    if nu <= 6:
        best = 0
        for order in itertools.permutations(left):
            for k in range(1, nu + 1):
                best = max(best, met_at_top_speed(a, t, node, list(order[:k]), vtop))
        assert best <= reach
    for _ in range(4):
        stops = data.draw(st.permutations(left))[: data.draw(st.integers(1, max(nu, 1)))]
        assert met_at_top_speed(a, t, node, stops, vtop) <= reach


@drawn_states
def test_miss_bound_counts_at_least_the_deadlines_any_completion_meets(
    n: int, seed: int, variant: int, data: st.DataObject
) -> None:
    # Moore and Hodgson's count over the state's least times between arrivals is at least
    # the deadlines any completion meets, from any label time
    a, vtop, _, node, scratch, nu, left = drawn_state(n, seed, variant, data)
    t = data.draw(st.floats(0.0, float(a.deadline_s[1:].max()), allow_nan=False))
    reach = on_time_most(t, nu, scratch[0], scratch[1], scratch[2], scratch[4])
    assert 0 <= reach <= nu
    assert_no_completion_meets_more(a, t, node, left, vtop, reach, data)


@drawn_states
def test_conflict_bound_counts_at_least_the_deadlines_any_completion_meets(
    n: int, seed: int, variant: int, data: st.DataObject
) -> None:
    # the waypoints still directly on time less the pairs and triples no order of which
    # meets them all is at least the deadlines any completion meets, from any label time
    a, vtop, s, node, scratch, nu, left = drawn_state(n, seed, variant, data)
    fixed = problem_bounds(*a[:9])
    t = data.draw(st.floats(0.0, float(a.deadline_s[1:].max()), allow_nan=False))
    reach = conflict_reach(t, s, node, nu, a.dist_m, a.deadline_s, fixed, scratch)
    assert 0 <= reach <= nu
    assert sorted(int(q) for q in scratch[IDS_ROW, :nu]) == left
    assert_no_completion_meets_more(a, t, node, left, vtop, reach, data)


@drawn_states
def test_a_candidates_miss_bound_never_falls_as_its_time_grows(
    n: int, seed: int, variant: int, data: st.DataObject
) -> None:
    # within a state, a later candidate is counted no more reachable deadlines than an
    # earlier one (so a candidate dominated by a dropped one is dropped too)
    a, _, s, node, scratch, nu, _ = drawn_state(n, seed, variant, data)
    kind, p, dist, pay, dl, sv, levels, mtom, m0, _ = a[:10]
    fixed = problem_bounds(kind, p, dist, pay, dl, sv, levels, mtom, m0)
    times = data.draw(
        st.lists(st.floats(0.0, float(dl[1:].max()), allow_nan=False), min_size=2, max_size=8)
    )
    cand = np.zeros((len(times), NCOL))
    cand[:, T] = times
    cand[:, M] = 0.0
    cand[:, E] = 0.0
    kept = bounded_candidates(
        cand, len(times), s, node, dist, pay, dl, sv, fixed, (fixed[4], 0.0, m0), 0.0,
        1e9, scratch, nu, nu, np.inf,
    )  # fmt: skip
    assert kept == len(times)  # nothing can beat a best that misses everything but ties
    reach = cand[:kept, NODE].copy()
    for i in range(kept):
        t = cand[i, T]
        # at most the conflict count at its own time, and no more than an earlier one's
        assert reach[i] <= conflict_reach(t, s, node, nu, dist, dl, fixed, scratch)
        for j in range(kept):
            if cand[j, T] <= t:
                assert reach[i] <= reach[j]


def latest_to_meet(a: KernelProblem, j: int, nodes: tuple[int, ...], vtop: float) -> float:
    """The latest departure (s) from node ``j`` at which some order of ``nodes`` flown
    directly at ``vtop`` (m/s) meets every deadline, by bisection on
    :func:`met_at_top_speed`."""
    lo, hi = -1e7, 1e7
    if not any(met_at_top_speed(a, lo, j, list(o), vtop) == len(nodes)
               for o in itertools.permutations(nodes)):  # fmt: skip
        return -np.inf
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        ok = any(met_at_top_speed(a, mid, j, list(o), vtop) == len(nodes)
                 for o in itertools.permutations(nodes))  # fmt: skip
        lo, hi = (mid, hi) if ok else (lo, mid)
    return lo


@given(n=st.integers(3, 8), seed=st.integers(0, 10_000), variant=st.integers(0, 2))
@settings(max_examples=20, deadline=None)
def test_pair_and_triple_times_are_the_latest_departures_that_meet_them_all(
    n: int, seed: int, variant: int
) -> None:
    # each table entry is the latest departure at which some order still meets every
    # deadline of its pair or triple (found by bisection on the flights themselves)
    a = arrays(problem_from_dict(instance(n, seed, variant)))
    vtop = float(a.levels_ms[-1])
    tau = pair_times(a.dist_m, a.deadline_s, a.service_s, vtop)
    by_deadline = np.argsort(a.deadline_s[1:], kind="mergesort")
    tau3 = triple_times(a.dist_m, a.deadline_s, a.service_s, vtop, by_deadline)
    for j in range(n + 1):
        for p, q in itertools.combinations(range(1, n + 1), 2):
            assert tau[j, p, q] == tau[j, q, p]
            want = latest_to_meet(a, j, (p, q), vtop)
            assert abs(tau[j, p, q] - want) <= PAIR_SLACK_S
        for r in range(n):
            for d1, d2 in itertools.combinations(range(1, TRIPLE_WINDOW + 1), 2):
                if r + d2 >= n:
                    assert np.isinf(tau3[j, r, d1, d2])
                    continue
                nodes = tuple(int(by_deadline[r + d]) + 1 for d in (0, d1, d2))
                want = latest_to_meet(a, j, nodes, vtop)
                assert abs(tau3[j, r, d1, d2] - want) <= PAIR_SLACK_S
        for p in range(1, n + 1):  # the diagonal: the least of each waypoint's pairs
            assert tau[j, p, p] == min(tau[j, p, q] for q in range(1, n + 1) if q != p)
        for r in range(n):  # entry (0, 0): the least of each place's triples
            assert tau3[j, r, 0, 0] == tau3[j, r, 1:, 1:].min()


def test_conflict_bound_is_tighter_than_moore_hodgson_somewhere() -> None:
    # not vacuous: on random instances some states' conflict bound is below Moore and
    # Hodgson's, and some only by the triples
    tighter = by_triples = 0
    for seed in range(40):
        a = arrays(problem_from_dict(instance(8, seed, seed % 3)))
        kind, p, dist, pay, dl, sv, levels, mtom, m0, _ = a[:10]
        fixed = problem_bounds(kind, p, dist, pay, dl, sv, levels, mtom, m0)
        pairs_only = (*fixed[:12], np.full_like(fixed[12], np.inf), *fixed[13:])
        scratch = np.zeros((SCRATCH_ROWS, 2 * 8 + 4))
        for node in range(1, 9):
            s = 1 << (node - 1)
            group_bounds(0, dist, sv, fixed[1], fixed[9], fixed[10], scratch)
            nu = state_bounds(s, node, dist, pay, dl, sv, fixed, (fixed[4], 0.0, m0), scratch)
            for t in np.linspace(0.0, float(dl[1:].max()), 25):
                mh = on_time_most(t, nu, scratch[0], scratch[1], scratch[2], scratch[4])
                cr = conflict_reach(t, s, node, nu, dist, dl, fixed, scratch)
                pr = conflict_reach(t, s, node, nu, dist, dl, pairs_only, scratch)
                tighter += cr < mh
                by_triples += cr < min(mh, pr)
    assert tighter > 0
    assert by_triples > 0


@given(seed=st.integers(0, 10_000), fractions=st.lists(st.floats(-0.1, 1.2), min_size=1))
@settings(max_examples=30, deadline=None)
def test_energy_per_metre_table_fills_each_entry_as_read(seed: int, fractions: list[float]) -> None:
    # an entry read (in any order) is the least energy per metre at the grid mass just
    # below, as a table filled all at once would hold it; nothing unread is filled
    from uavplan.solvers._kernels.exact_bounded_mass import GRID, epm_grid, grid_epm

    a = arrays(problem_from_dict(instance(6, seed, 0)))
    kind, p, _, pay, _, _, levels, mtom, m0 = a[:9]
    light = m0 - float(pay[pay > 0].sum())
    grid, at = epm_grid(kind, p, levels, mtom, light, m0)
    base, step = at[0], at[1]
    row = np.empty(levels.size)
    assert (grid < 0.0).all()  # nothing filled before it is read
    walked = 0
    for f in fractions:
        mass = base + f * (m0 - base)
        got = grid_epm(grid, at, mass)
        t = int(np.floor((mass - base) / step - 1e-6))
        if t < 0 and mass < base:
            assert got == 0.0
            continue
        t = min(max(t, 0), GRID)
        while t >= 0 and power_row(kind, p, base + t * step, levels, mtom, row, False) < 0:
            t -= 1
            walked += 1
        k = power_row(kind, p, base + t * step, levels, mtom, row, False) if t >= 0 else -1
        assert got == (row[k] / levels[k] if k >= 0 else 0.0)
    # each read fills its entry and, where no level is allowed, those it walked down
    assert int((grid >= 0.0).sum()) <= len(fractions) * (1 + walked)


@given(seed=st.integers(0, 10_000), n=st.integers(2, 14), bits=st.integers(0, 2**14 - 1))
@settings(max_examples=40, deadline=None)
def test_presorted_orders_give_the_sorted_unvisited_values(seed: int, n: int, bits: int) -> None:
    # the per-node orders of the bounds list a state's unvisited waypoints' distances and
    # detours in increasing order, as sorting them would, and the payload order gives the
    # sorted payloads (pickups as 0): the bounds read them instead of sorting
    from uavplan.solvers._kernels.exact_bounded_tables import unvisited_in

    a = arrays(problem_from_dict(instance(n, seed, 2)))
    kind, p, dist, pay, dl, sv, levels, mtom, m0 = a[:9]
    fixed = problem_bounds(kind, p, dist, pay, dl, sv, levels, mtom, m0)
    near, by_detour, by_pay = fixed[15], fixed[16], fixed[17]
    for node in range(n + 1):
        s = bits & ((1 << n) - 1)
        if node > 0:
            s |= 1 << (node - 1)
        left = [q for q in range(n) if not (s >> q) & 1]
        direct, detour = np.full(n, -1.0), np.full(n, -1.0)
        unvisited_in(near, node, s, dist, False, direct)
        unvisited_in(by_detour, node, s, dist, True, detour)
        want = sorted(float(dist[node, q + 1]) for q in left)
        assert direct[: len(left)].tolist() == want
        want = sorted(float(dist[node, q + 1] + dist[q + 1, 0]) for q in left)
        assert detour[: len(left)].tolist() == want
        assert (detour[len(left) :] == -1.0).all()
    assert sorted(by_pay.tolist()) == list(range(n))
    payloads = np.maximum(pay[1:], 0.0)[by_pay]
    assert (np.diff(payloads) >= 0).all()
