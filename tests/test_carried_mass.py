"""The carried mass is one correctly rounded sum, so kernels and evaluator agree to the bit,
and a budget at the knife-edge between two summation orders never yields an infeasible plan."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import uavplan
from tests.helpers import local_problem
from tests.strategies import problems
from uavplan.carried_mass import mass_add, mass_begin, mass_value, new_accumulator, set_mass
from uavplan.problem import Problem
from uavplan.schedule import evaluate
from uavplan.solvers import solve
from uavplan.tolerances import ENERGY_TOL_WH

payloads = st.lists(
    st.one_of(
        st.floats(-0.5, 0.5, allow_nan=False),
        st.decimals("-0.5", "0.5", places=3).map(float),
        st.just(0.0),
    ),
    max_size=30,
)


@given(st.floats(0.01, 10.0), payloads, st.randoms())
def test_mass_is_the_correctly_rounded_sum_in_any_order(
    m0: float, pays: list[float], rnd: random.Random
) -> None:
    expected = math.fsum([m0, *(-x for x in pays)])
    shuffled = list(pays)
    rnd.shuffle(shuffled)
    for order in (pays, shuffled, sorted(pays)):
        acc = new_accumulator()
        c = mass_begin(acc, m0)
        for x in order:
            c = mass_add(acc, c, -x)
        assert mass_value(acc, c) == expected


@given(st.floats(0.01, 10.0), st.lists(st.floats(-0.5, 0.5), min_size=1, max_size=12))
def test_set_mass_matches_the_sum(m0: float, pays: list[float]) -> None:
    pay = np.array([0.0, *pays])
    for members in (0, 1, (1 << len(pays)) - 1, 0b1010101 & ((1 << len(pays)) - 1)):
        terms = [-pays[b] for b in range(len(pays)) if (members >> b) & 1]
        assert set_mass(m0, pay, members, new_accumulator()) == math.fsum([m0, *terms])


@given(problems(max_n=7), st.randoms())
def test_leg_mass_depends_only_on_the_visited_set(problem: Problem, rnd: random.Random) -> None:
    """Two orders that share a visited prefix set fly the next leg at the same mass."""
    idx = list(range(problem.n))
    rnd.shuffle(idx)
    other = list(idx)
    k = len(idx) - 1
    other[:k] = reversed(idx[:k])
    speeds = [float(problem.drone.speed_levels_ms[0])] * (problem.n + 1)
    a = evaluate(problem, idx, speeds)
    b = evaluate(problem, other, speeds)
    assert a.legs[k].mass_kg == b.legs[k].mass_kg
    m0 = problem.takeoff_mass_kg
    terms = [-problem.waypoints[i].payload_kg for i in idx[:k]]
    assert a.legs[k].mass_kg == math.fsum([m0, *terms])


KNIFE_PAYLOADS = (0.03, 0.2, 0.1, 0.13, 0.13)


def knife_problem(battery_wh: float) -> Problem:
    """Five drops on quad-1kg, no reserve, loose deadlines: only the energy budget binds."""
    rng = np.random.default_rng(3)
    wps = [
        {
            "id": f"w{i}",
            "x_m": float(rng.uniform(-800, 800)),
            "y_m": float(rng.uniform(-800, 800)),
            "payload_kg": pay,
            "deadline_s": 1e4,
            "app": "a",
        }
        for i, pay in enumerate(KNIFE_PAYLOADS)
    ]
    return local_problem(wps, battery_wh=battery_wh, reserve_wh=0.0)


def test_budget_at_the_knife_edge_plans_feasibly() -> None:
    """Budgets a few 1e-12 Wh around the optimal plan's energy (less the tolerance), where a
    mass summed in another order than the evaluator's puts the kernel's energy on the
    other side of the budget: every method returns a feasible plan, never an error."""
    best = solve(knife_problem(44.4), "exact")
    assert best.optimal and not best.skipped
    edge = best.energy_wh - ENERGY_TOL_WH
    for k in range(-12, 5):
        problem = knife_problem(edge + k * 2e-12)
        for method in ("exact", "auto", "brute", "anneal", "greedy", "ils"):
            plan = solve(problem, method, time_limit_s=30.0)
            assert plan.feasible, (k, method, plan.violations)
            assert plan.energy_wh <= problem.drone.energy_budget_wh + ENERGY_TOL_WH
        exact = solve(problem, "exact", time_limit_s=30.0)
        brute = solve(problem, "brute", time_limit_s=30.0)
        assert exact.objective[:2] == brute.objective[:2], k
        assert exact.energy_wh == pytest.approx(brute.energy_wh, rel=1e-12), k


def test_knife_edge_plan_json_round_trip() -> None:
    """The plan the CLI would print at the edge is judged feasible again from its order."""
    best = solve(knife_problem(44.4), "exact")
    problem = knife_problem(best.energy_wh - ENERGY_TOL_WH - 12e-12)
    plan = uavplan.solve(problem, "auto")
    again = evaluate(problem, list(plan.order), list(plan.speeds_ms))
    assert again.feasible and again.energy_wh == plan.energy_wh


@given(problems(max_n=7))
def test_kernel_energies_equal_the_evaluator_bit_for_bit(problem: Problem) -> None:
    """Each kernel's own energy figure for its plan is exactly the evaluator's."""
    from uavplan.solvers._kernels import brute_kernel, exact_kernel, greedy_kernel
    from uavplan.solvers.base import arrays

    a = arrays(problem)
    n = problem.n
    results = [
        greedy_kernel(a, 0.0)[:6],
        brute_kernel(a, 0.0)[1:7],
        exact_kernel(a, n + 1, n + 1, np.inf, 0.0, 1 << 20)[1:7],
    ]
    for order, nv, lvl, _m, _s, e in results:
        if not np.isfinite(e) or nv == 0:
            continue
        visit = [int(i) for i in order[:nv]]
        speeds = [float(a.levels_ms[int(k)]) for k in lvl[: nv + 1]]
        assert evaluate(problem, visit, speeds).energy_wh == e
