"""Greedy, annealing and the fixed-order speed DP under flight timing: their plans are
feasible, the kernels' own figures are the evaluator's bit for bit, the speed DP is optimal
over the speed levels, and the pure-Python path gives the compiled path's plans."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from tests.helpers import EXAMPLES, assert_consistent, local_problem, run_pure_python
from tests.strategies import problems
from uavplan.errors import ProblemError
from uavplan.flight.planning import with_timing
from uavplan.problem import Problem, Start, direct_return, load_problem
from uavplan.schedule import Plan, evaluate
from uavplan.solvers import anneal, greedy
from uavplan.solvers._kernels import anneal_kernel, greedy_kernel, speeds_kernel
from uavplan.solvers.base import arrays
from uavplan.solvers.speeds import best_speeds
from uavplan.tolerances import ENERGY_TOL_WH

FIRMWARES = ("ardupilot", "px4")


def flight(problem: Problem, firmware: str) -> Problem:
    """``problem`` under the firmware's flight timing; rejects (hypothesis) a problem whose
    budget does not even cover the take-off and the landing."""
    p = with_timing(problem, "flight", firmware)
    assume(evaluate(p, [], [direct_return(p)[0]]).feasible)
    return p


@st.composite
def flight_problems(draw: st.DrawFn) -> Problem:
    """Random problems of :func:`tests.strategies.problems` under flight timing on either
    firmware, some with a start state in the air (anywhere, at a clock that may be past
    some deadlines, with extra parcels on board and part of the battery left)."""
    p = flight(draw(problems(max_n=6)), draw(st.sampled_from(FIRMWARES)))
    if draw(st.booleans()):
        coord = st.floats(-1500, 1500, allow_nan=False)
        start = Start(
            x_m=draw(coord),
            y_m=draw(coord),
            time_s=draw(st.floats(0, 600, allow_nan=False)),
            carried_kg=draw(st.sampled_from([0.0, 0.05])),
            energy_wh=p.drone.battery_wh * draw(st.floats(0.2, 1.0)),
        )
        try:
            p = p.replace(start=start)
        except ProblemError:
            assume(False)
        assume(evaluate(p, [], [direct_return(p)[0]]).feasible)
    return p


def judged(problem: Problem, order: np.ndarray, nv: int, lvl: np.ndarray) -> Plan:
    """The evaluator's plan for a kernel's (order, visited count, levels)."""
    levels = problem.drone.speed_levels_ms
    return evaluate(
        problem, [int(i) for i in order[:nv]], [float(levels[int(k)]) for k in lvl[: nv + 1]]
    )


def assert_same_figures(plan: Plan, missed: int, skipped: int, energy_wh: float) -> None:
    """The kernel's claimed (misses, skips, energy) are the evaluator's, bit for bit."""
    assert plan.feasible, plan.violations
    assert (plan.missed, len(plan.skipped)) == (missed, skipped)
    assert plan.energy_wh == energy_wh


@given(flight_problems())
@settings(max_examples=40, suppress_health_check=[HealthCheck.filter_too_much])
def test_kernel_figures_are_the_evaluators_under_flight(p: Problem) -> None:
    a = arrays(p)
    order, nv, lvl, m, s, e, _, cut = greedy_kernel(a, 0.0)
    assert not cut
    assert_same_figures(judged(p, order, nv, lvl), m, s, e)

    seen = set(order[:nv].tolist())
    perm0 = np.array([*order[:nv], *(i for i in range(p.n) if i not in seen)], dtype=np.int64)
    perm, nv2, lvl2, m2, s2, e2, _, _ = anneal_kernel(a, perm0, nv, lvl, 300, 1.0, 1e-3, 7, 0.0)
    assert np.isfinite(e2)  # the greedy seed is feasible, so the best is
    assert_same_figures(judged(p, perm, nv2, lvl2), m2, s2, e2)

    found, m3, e3, lvl3, _, _ = speeds_kernel(a, perm, nv2, 0.0)
    assert found  # the annealer's levels fit, so the best levels for its order exist
    assert_same_figures(judged(p, perm, nv2, lvl3), m3 + p.n - nv2, p.n - nv2, e3)
    assert (m3 + p.n - nv2, p.n - nv2, e3) <= (m2, s2, e2)


@given(flight_problems())
@settings(max_examples=25, suppress_health_check=[HealthCheck.filter_too_much])
def test_greedy_and_anneal_plans_are_feasible_under_flight(p: Problem) -> None:
    g = greedy.solve(p, time_limit_s=20.0)
    an = anneal.solve(p, time_limit_s=20.0, seed=2, iterations=400)
    for plan in (g, an):
        assert plan.problem.timing == "flight"
        assert_consistent(p, plan)
        assert "optimised_under" not in plan.stats
    assert an.objective <= g.objective


@st.composite
def tiny_flight_problems(draw: st.DrawFn) -> tuple[Problem, list[int], float]:
    """Problems of 1 to 3 waypoints with 2 to 5 speed levels under flight timing, a visiting
    order of some of them (few enough level vectors to enumerate them all) and where to put
    the energy budget among the energies of those vectors (0: the least, 1: the most)."""
    n = draw(st.integers(1, 3))
    # short legs too, where a slower level can cost less than a faster one in flight
    reach = draw(st.sampled_from([1200.0, 40.0, 6.0]))
    coord = st.floats(-reach, reach, allow_nan=False)
    wps = [
        {
            "id": f"w{i}",
            "x_m": draw(coord),
            "y_m": draw(coord),
            "payload_kg": draw(st.floats(-0.1, 0.15, allow_nan=False)),
            "deadline_s": draw(st.floats(20, 500, allow_nan=False)),
            "app": "a",
            "service_s": draw(st.sampled_from([0.0, 2.5, 12.0])),
        }
        for i in range(n)
    ]
    v_min = draw(st.sampled_from([2.0, 3.0]))
    problem = local_problem(
        wps,
        v_min_ms=v_min,
        v_max_ms=v_min + draw(st.sampled_from([2.0, 4.0, 8.0])),
        speed_step_ms=2.0,
    )
    p = flight(problem, draw(st.sampled_from(FIRMWARES)))
    order = draw(st.permutations(range(n)))[: draw(st.integers(1, n))]
    return p, list(order), draw(st.floats(-0.05, 1.0))


def with_budget(problem: Problem, budget_wh: float) -> Problem:
    """``problem`` with the reserve that leaves ``budget_wh`` (Wh) to fly."""
    d = problem.drone
    reserve = d.battery_wh * d.initial_charge - budget_wh
    return problem.replace(drone=dataclasses.replace(d, reserve_wh=reserve))


@given(tiny_flight_problems())
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
def test_best_speeds_is_optimal_over_levels_under_flight(
    case: tuple[Problem, list[int], float],
) -> None:
    roomy, order, where = case
    levels = [float(v) for v in roomy.drone.speed_levels_ms]
    plans = [
        evaluate(roomy, order, list(speeds))
        for speeds in itertools.product(levels, repeat=len(order) + 1)
    ]
    plans = [plan for plan in plans if not any("speed" in v for v in plan.violations)]
    assume(plans)
    energies = sorted(plan.energy_wh for plan in plans)
    budget = energies[0] + where * (energies[-1] - energies[0])
    assume(0 < budget < roomy.drone.battery_wh * roomy.drone.initial_charge)
    p = with_budget(roomy, budget)
    fits = [plan for plan in plans if plan.energy_wh <= p.energy_budget_wh + ENERGY_TOL_WH]
    dp = best_speeds(p, order)
    if not fits:
        assert dp is None
        return
    best = min(fits, key=lambda plan: (plan.missed, plan.energy_wh))
    assert dp is not None
    assert_consistent(p, dp)
    assert dp.missed == best.missed
    assert dp.energy_wh <= best.energy_wh * (1 + 1e-12)


SCRIPT = """
import json, sys
from uavplan._jit import HAVE_NUMBA
from uavplan.flight.planning import with_timing
from uavplan.problem import load_problem
from uavplan.solvers import anneal, greedy
from uavplan.solvers.speeds import best_speeds
from uavplan.tolerances import ENERGY_TOL_WH
out = {"numba": HAVE_NUMBA}
for firmware in ("ardupilot", "px4"):
    p = with_timing(load_problem(sys.argv[1]), "flight", firmware)
    plans = {
        "greedy": greedy.solve(p, time_limit_s=120),
        "anneal": anneal.solve(p, time_limit_s=120, seed=4, iterations=300),
    }
    plans["speeds"] = best_speeds(p, list(plans["anneal"].order)[::-1])
    for m, plan in plans.items():
        out[firmware + "/" + m] = [list(plan.order), list(plan.speeds_ms), plan.energy_wh]
print(json.dumps(out))
"""


def test_pure_python_matches_compiled_under_flight() -> None:
    f = str(EXAMPLES / "five_stops_local.json")
    pure = run_pure_python(SCRIPT, f)
    assert pure.pop("numba") is False
    for firmware in FIRMWARES:
        p = with_timing(load_problem(f), "flight", firmware)
        an = anneal.solve(p, time_limit_s=120, seed=4, iterations=300)
        dp = best_speeds(p, list(an.order)[::-1])
        assert dp is not None
        for m, plan in (
            ("greedy", greedy.solve(p, time_limit_s=120)),
            ("anneal", an),
            ("speeds", dp),
        ):
            order, speeds, energy = pure[f"{firmware}/{m}"]
            assert (order, speeds) == (list(plan.order), list(plan.speeds_ms)), (firmware, m)
            # libm and LLVM may differ in the last bit of pow/sqrt
            assert energy == pytest.approx(plan.energy_wh, rel=1e-12), (firmware, m)
