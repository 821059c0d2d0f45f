"""Iterated local search: feasible and consistent plans, never better than a proven
optimum, reproducible from the seed (compiled or pure Python), and what ``auto`` runs past
exact's reach."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import uavplan
from tests.helpers import EXAMPLES, assert_consistent, local_problem, run_cli, run_pure_python
from tests.strategies import problems
from uavplan.errors import OptionError
from uavplan.flight.planning import with_timing
from uavplan.problem import Problem
from uavplan.solvers import exact, ils, solve


def random_problem(n: int, seed: int, **drone: float) -> Problem:
    """n deliveries and pickups scattered over 3 km, deadlines from tight to loose."""
    rng = np.random.default_rng(seed)
    wps = [
        {
            "id": f"w{i}",
            "x_m": float(rng.uniform(-1500, 1500)),
            "y_m": float(rng.uniform(-1500, 1500)),
            "payload_kg": float(rng.uniform(-0.01, 0.03)),
            "deadline_s": float(rng.uniform(200, 1500)),
            "app": "a",
            "service_s": float(rng.choice([0.0, 10.0])),
        }
        for i in range(n)
    ]
    return local_problem(wps, **drone)


def key(plan: uavplan.Plan) -> tuple[list[str], list[float], float]:
    return list(plan.order), list(plan.speeds_ms), plan.energy_wh


@given(problems(max_n=7), st.integers(0, 1000))
def test_every_plan_is_feasible_and_what_the_evaluator_says(problem: Problem, seed: int) -> None:
    plan = solve(problem, "ils", seed=seed, evaluations=3000)
    assert plan.method == "ils" and not plan.optimal
    assert_consistent(problem, plan)
    assert plan.objective <= solve(problem, "greedy").objective


@given(problems(max_n=7, min_n=2))
@settings(max_examples=30)
def test_never_better_than_the_proven_optimum(problem: Problem) -> None:
    opt = solve(problem, "exact", time_limit_s=30.0)
    assert opt.optimal
    plan = solve(problem, "ils", seed=2, evaluations=5000)
    assert (plan.missed, len(plan.skipped)) >= (opt.missed, len(opt.skipped))
    if (plan.missed, len(plan.skipped)) == (opt.missed, len(opt.skipped)):
        assert plan.energy_wh >= opt.energy_wh * (1 - 1e-12)


def test_same_seed_same_plan() -> None:
    p = random_problem(40, 3, initial_charge=0.6)
    a = solve(p, "ils", seed=9, evaluations=60_000)
    b = solve(p, "ils", seed=9, evaluations=60_000)
    assert key(a) == key(b)
    assert (a.stats["evaluations"], a.stats["kicks"]) == (b.stats["evaluations"], b.stats["kicks"])
    assert a.stats["status"] == "complete"
    assert a.stats["evaluations"] >= 60_000


def test_reaches_the_optimum_exact_proves_and_bounds_it() -> None:
    p = random_problem(12, 8, initial_charge=0.5)
    found = solve(p, "ils", seed=0)
    opt = exact.solve(p, time_limit_s=60.0, incumbent=found)
    assert opt.optimal
    assert found.objective[:2] == opt.objective[:2]
    assert found.energy_wh == pytest.approx(opt.energy_wh, rel=1e-9)


def test_exact_past_15_waypoints_starts_from_ils_and_proves_the_same_optimum() -> None:
    p = random_problem(16, 5, initial_charge=0.5)
    proven = exact.solve(p, time_limit_s=120.0)
    assert proven.optimal and proven.stats["incumbent"] == "ils"
    own = solve(p, "ils", seed=0)
    assert proven.objective <= own.objective
    other = exact.solve(p, time_limit_s=120.0, incumbent=solve(p, "anneal", seed=0))
    assert other.optimal and other.objective[:2] == proven.objective[:2]
    assert other.energy_wh == pytest.approx(proven.energy_wh, abs=1e-6)
    assert_consistent(p, proven)


def test_exact_runs_the_bounded_kernel_past_15_waypoints_with_the_layered_plan() -> None:
    p = random_problem(17, 2, initial_charge=0.6)
    assert exact.default_kernel(p) == "bounded"
    bounded = solve(p, "exact", time_limit_s=120.0)
    layered = exact.solve(p, time_limit_s=120.0, kernel="layered")
    assert bounded.stats["kernel"] == "bounded" and layered.stats["kernel"] == "layered"
    assert bounded.optimal and layered.optimal
    assert (bounded.order, bounded.speeds_ms, repr(bounded.energy_wh)) == (
        layered.order,
        layered.speeds_ms,
        repr(layered.energy_wh),
    )
    assert bounded.stats["labels_stored"] <= layered.stats["labels_stored"]


def test_exact_takes_up_to_40_waypoints_under_cruise_timing_and_20_under_flight() -> None:
    p = random_problem(24, 5, initial_charge=0.5)
    plan = solve(p, "exact", time_limit_s=60.0)
    assert plan.optimal and plan.stats["kernel"] == "bounded"
    assert plan.objective <= solve(p, "ils", seed=0).objective
    assert_consistent(p, plan)
    assert exact.supports(random_problem(40, 1)) and not exact.supports(random_problem(41, 1))
    flown = with_timing(random_problem(21, 1), "flight", "ardupilot")
    assert not exact.supports(flown) and exact.default_kernel(flown) == "layered"
    with pytest.raises(OptionError, match="method: exact does not support n = 21"):
        solve(flown, "exact")
    # auto keeps exact to n <= 20 and runs ils past it
    assert solve(random_problem(21, 1), "auto", time_limit_s=5.0).method == "auto/ils"


def test_the_time_limit_stops_a_long_search_and_says_so() -> None:
    p = random_problem(60, 4)
    plan = solve(p, "ils", time_limit_s=0.2, evaluations=10**12)
    assert plan.stats["status"] == "time_limit"
    assert plan.stats["evaluations"] < 10**12
    assert_consistent(p, plan)


def test_refuses_a_negative_budget() -> None:
    p = random_problem(5, 1)
    with pytest.raises(ValueError, match="evaluations"):
        solve(p, "ils", evaluations=-1)


def test_default_budget_grows_then_falls_with_n() -> None:
    budgets = [ils.default_evaluations(n) for n in (1, 2, 12, 20, 30, 100, 1000)]
    assert budgets[0] == budgets[1] == ils.MIN_EVALUATIONS
    assert budgets[2] < budgets[3]
    assert budgets[3] > budgets[4] > budgets[5] > budgets[6] >= ils.MIN_EVALUATIONS


def test_auto_past_exact_runs_ils_on_its_budget_reproducibly() -> None:
    p = random_problem(24, 11)
    first = solve(p, "auto", time_limit_s=30.0, seed=5)
    again = solve(p, "auto", time_limit_s=30.0, seed=5)
    plain = solve(p, "ils", time_limit_s=30.0, seed=5)
    assert first.method == "auto/ils" and not first.optimal
    assert first.stats["evaluations"] >= ils.default_evaluations(24)
    assert first.stats["status"] == "complete"
    assert key(first) == key(again) == key(plain)
    assert_consistent(p, first)
    assert first.objective <= solve(p, "anneal", seed=5).objective


SCRIPT = """
import json, sys
import uavplan
from uavplan._jit import HAVE_NUMBA
out = {"numba": HAVE_NUMBA}
for f in sys.argv[1:]:
    p = uavplan.load_problem(f)
    plan = uavplan.solve(p, "ils", time_limit_s=600, seed=3, evaluations=4000)
    out[f] = [list(plan.order), list(plan.speeds_ms), plan.energy_wh, plan.stats["evaluations"]]
print(json.dumps(out))
"""


def test_pure_python_gives_the_compiled_plans() -> None:
    files = [str(EXAMPLES / "five_stops_local.json"), str(EXAMPLES / "campus_deliveries.json")]
    pure = run_pure_python(SCRIPT, *files)
    assert pure["numba"] is False
    for f in files:
        plan = solve(uavplan.load_problem(f), "ils", time_limit_s=600, seed=3, evaluations=4000)
        order, speeds, energy, evals = pure[f]
        assert (order, speeds, evals) == (
            list(plan.order),
            list(plan.speeds_ms),
            plan.stats["evaluations"],
        ), f
        # libm and LLVM may differ in the last bit of pow/sqrt
        assert energy == pytest.approx(plan.energy_wh, rel=1e-12), f


def test_the_command_line_takes_an_evaluation_budget() -> None:
    f = str(EXAMPLES / "campus_deliveries.json")
    res = run_cli("plan", f, "--method", "ils", "--evaluations", "700", "--json")
    assert res.code == 0
    doc = res.json()
    assert doc["method"] == "ils" and doc["feasible"]
    assert doc["stats"]["evaluation_budget"] == 700
    res = run_cli("plan", f, "--method", "ils", "--evaluations", "-3")
    assert res.code == 2
    assert res.error_line.startswith("error: --evaluations")


def test_the_search_reads_the_clock_once_every_clock_every_evaluations() -> None:
    # the time limit's clock is read at the first check and then only once CLOCK_EVERY
    # more evaluations have been made, whatever the steps between the checks
    import numpy as np

    from uavplan.solvers._kernels.ils import CLOCK_EVERY, clock_due

    next_read = np.zeros(1, dtype=np.int64)
    checks = list(range(0, 20 * CLOCK_EVERY, 37))
    due = [e for e in checks if clock_due(next_read, e)]
    assert due[0] == 0
    gaps = np.diff(due)
    assert (gaps >= CLOCK_EVERY).all() and (gaps < CLOCK_EVERY + 37).all()
    assert len(due) >= 19
