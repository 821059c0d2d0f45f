"""Solvers: invariants over random problems (hypothesis), agreement with brute force,
determinism, and skipping only when energy forces it."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import uavplan
from tests.helpers import EXAMPLES, assert_consistent, assert_exact_equals_brute, local_problem
from tests.strategies import problems
from uavplan.problem import Problem
from uavplan.schedule import evaluate
from uavplan.solvers import best_speeds, solve
from uavplan.tolerances import ENERGY_TIE_WH

METHODS = ["greedy", "anneal", "exact", "brute", "auto"]


@given(problems(max_n=6))
def test_every_solver_returns_a_feasible_consistent_plan(problem: Problem) -> None:
    for method in METHODS:
        plan = solve(problem, method, time_limit_s=20.0, seed=1)
        assert_consistent(problem, plan)


@given(problems(max_n=7, min_n=2))
@settings(max_examples=30)
def test_exact_equals_brute_force(problem: Problem) -> None:
    assert_exact_equals_brute(problem)


@given(problems(max_n=7))
def test_exact_le_anneal_le_greedy_in_missed(problem: Problem) -> None:
    g = solve(problem, "greedy")
    a = solve(problem, "anneal", seed=3)
    e = solve(problem, "exact", time_limit_s=30.0)
    assert e.optimal
    assert e.missed <= a.missed <= g.missed
    assert e.objective[:2] <= a.objective[:2] <= g.objective[:2]
    # equal misses and skips: exact's energy is the least, up to the tie slack it breaks ties by
    if e.objective[:2] == a.objective[:2]:
        assert e.energy_wh <= a.energy_wh + ENERGY_TIE_WH


@given(problems(max_n=5, min_n=1))
@settings(max_examples=25)
def test_skips_only_when_energy_forces_them(problem: Problem) -> None:
    plan = solve(problem, "exact", time_limit_s=30.0)
    order = list(plan.order)
    for wid in plan.skipped:
        # inserting the skipped waypoint anywhere either breaks the budget for every choice of
        # speeds, or costs more misses than the optimum has
        for pos in range(len(order) + 1):
            trial = best_speeds(problem, [*order[:pos], wid, *order[pos:]])
            assert trial is None or trial.missed > plan.missed


def test_exact_matches_an_enumeration_written_here(five_local: Problem) -> None:
    # every permutation of all five stops, each with its best speeds (via the fixed-order DP)
    best = None
    for perm in itertools.permutations(range(five_local.n)):
        plan = best_speeds(five_local, list(perm))
        if plan is not None and (best is None or plan.objective < best.objective):
            best = plan
    ex = solve(five_local, "exact")
    assert best is not None and ex.optimal
    assert not ex.skipped
    assert ex.objective[:2] == best.objective[:2]
    assert ex.energy_wh == pytest.approx(best.energy_wh, rel=1e-12)


def test_best_speeds_beats_every_uniform_speed(five_local: Problem) -> None:
    order = ["C", "A", "B", "E", "D"]
    opt = best_speeds(five_local, order)
    assert opt is not None
    for v in five_local.drone.speed_levels_ms:
        uni = evaluate(five_local, order, [float(v)] * 6)
        if uni.feasible:
            assert opt.objective <= uni.objective


def test_same_seed_same_plan(campus: Problem) -> None:
    a = solve(campus, "anneal", seed=7, iterations=3000)
    b = solve(campus, "anneal", seed=7, iterations=3000)
    assert (a.order, a.speeds_ms, a.stats["accepted"]) == (
        b.order,
        b.speeds_ms,
        b.stats["accepted"],
    )


def test_auto_proves_the_campus_optimum(campus: Problem) -> None:
    plan = uavplan.solve(campus)
    assert plan.optimal and plan.method == "auto/exact"
    assert_consistent(campus, plan)


def test_energy_short_instance_still_gets_a_plan() -> None:
    far = [
        {
            "id": f"f{i}",
            "x_m": 4000.0 * np.cos(i),
            "y_m": 4000.0 * np.sin(i),
            "payload_kg": 0.1,
            "deadline_s": 2000.0,
            "app": "a",
        }
        for i in range(6)
    ]
    p = local_problem(far, initial_charge=0.35)
    for method in METHODS:
        plan = solve(p, method, time_limit_s=10.0)
        assert_consistent(p, plan)
        assert plan.skipped  # the battery cannot reach all six
    assert solve(p, "exact").objective == solve(p, "brute").objective


def test_exact_goes_past_brute_force_sizes() -> None:
    rng = np.random.default_rng(5)
    wps = [
        {
            "id": f"w{i}",
            "x_m": float(x),
            "y_m": float(y),
            "payload_kg": float(m),
            "deadline_s": float(d),
            "app": "a",
        }
        for i, (x, y, m, d) in enumerate(
            zip(  # noqa: B905 - equal lengths by construction
                rng.uniform(-1200, 1200, 13),
                rng.uniform(-1200, 1200, 13),
                rng.uniform(0.01, 0.05, 13),
                rng.uniform(200, 1200, 13),
            )
        )
    ]
    p = local_problem(wps)
    plan = solve(p, "exact", time_limit_s=60.0)
    assert plan.optimal
    assert_consistent(p, plan)
    assert plan.objective <= solve(p, "anneal").objective


def test_unsupported_sizes_and_methods_are_refused() -> None:
    wps = [
        {
            "id": f"w{i}",
            "x_m": float(i),
            "y_m": 0.0,
            "payload_kg": 0.0,
            "deadline_s": 10.0,
            "app": "a",
        }
        for i in range(10)
    ]
    p = local_problem(wps)
    with pytest.raises(ValueError, match="brute does not support n = 10"):
        solve(p, "brute")
    with pytest.raises(ValueError, match="unknown 'magic'"):
        solve(p, "magic")


@given(st.integers(0, 2**31 - 1))
@settings(max_examples=10)
def test_any_seed_gives_a_consistent_plan(seed: int) -> None:
    p = uavplan.load_problem(EXAMPLES / "five_stops_local.json")
    assert_consistent(p, solve(p, "anneal", seed=seed, iterations=500))


def test_auto_past_exact_runs_the_local_search() -> None:
    rng = np.random.default_rng(11)
    n = 24
    wps = [
        {
            "id": f"w{i}",
            "x_m": float(rng.uniform(-1500, 1500)),
            "y_m": float(rng.uniform(-1500, 1500)),
            "payload_kg": float(rng.uniform(0.005, 0.03)),
            "deadline_s": float(rng.uniform(200, 1500)),
            "app": "a",
        }
        for i in range(n)
    ]
    p = local_problem(wps)
    auto = solve(p, "auto", time_limit_s=30.0, seed=0)
    plain = solve(p, "anneal", seed=0)
    assert_consistent(p, auto)
    assert auto.method == "auto/ils" and not auto.optimal
    assert auto.objective <= plain.objective
