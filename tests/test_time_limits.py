"""A time limit that cuts a solver still gives a feasible plan and says ``time_limit``.

These tests assert on the status and the plan, never on wall time (which
``benchmarks/time_limits.py`` measures)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.helpers import local_problem, run_pure_python
from uavplan.problem import Problem
from uavplan.solvers import solve
from uavplan.solvers.speeds import best_speeds_within

TINY_S = 1e-3


def scattered(n: int, seed: int = 0, radius_m: float = 1500.0) -> Problem:
    """n waypoints on a disc of ``radius_m`` (m), parcels summing to under 0.9 kg, mixed
    deadlines."""
    rng = np.random.default_rng(seed)
    per = min(0.05, 0.6 / n)
    wps = [
        {
            "id": f"w{i}",
            "x_m": float(radius_m * np.sqrt(rng.random()) * np.cos(th)),
            "y_m": float(radius_m * np.sqrt(rng.random()) * np.sin(th)),
            "payload_kg": float(rng.uniform(0.4, 1.6) * per),
            "deadline_s": float(rng.uniform(0.2, 1.0) * min(n, 20) * 300.0),
            "app": "a",
        }
        for i, th in enumerate(rng.random(n) * 2 * np.pi)
    ]
    return local_problem(wps)


def assert_cut_but_feasible(plan_status: object, feasible: bool) -> None:
    assert plan_status == "time_limit"
    assert feasible


@pytest.mark.parametrize("method", ["exact", "auto"])
def test_tiny_limit_cuts_exact_at_n20(method: str) -> None:
    plan = solve(scattered(20), method, time_limit_s=TINY_S)
    assert_cut_but_feasible(plan.stats["status"], plan.feasible)
    assert not plan.optimal


def test_tiny_limit_cuts_greedy_and_anneal_on_a_large_problem() -> None:
    problem = scattered(600)
    for method in ("greedy", "anneal", "auto"):
        plan = solve(problem, method, time_limit_s=TINY_S)
        assert_cut_but_feasible(plan.stats["status"], plan.feasible)
        assert len(plan.order) + len(plan.skipped) == problem.n


def test_tiny_limit_cuts_brute() -> None:
    plan = solve(scattered(9), "brute", time_limit_s=TINY_S)
    assert_cut_but_feasible(plan.stats["status"], plan.feasible)
    assert not plan.optimal


def test_tiny_limit_cuts_the_speed_levels_dp() -> None:
    problem = scattered(3000, radius_m=2.0)  # a flight through all 3000 fits the battery
    plan, cut = best_speeds_within(problem, list(range(3000)), TINY_S / 10)
    assert cut and plan is None
    plan, cut = best_speeds_within(problem, list(range(3000)), None)
    assert not cut and plan is not None and plan.stats["status"] == "complete"


def test_unhurried_runs_report_their_status() -> None:
    problem = scattered(8)
    assert solve(problem, "exact", time_limit_s=60).stats["status"] == "optimal"
    assert solve(problem, "auto", time_limit_s=60).stats["status"] == "optimal"
    assert solve(problem, "brute", time_limit_s=60).stats["status"] == "optimal"
    assert solve(problem, "greedy", time_limit_s=60).stats["status"] == "complete"
    assert solve(problem, "anneal", time_limit_s=60).stats["status"] == "complete"


PURE_SCRIPT = """
import json, sys
sys.path.insert(0, sys.argv[1])
from tests.test_time_limits import scattered
from uavplan._jit import HAVE_NUMBA
from uavplan.solvers import solve
out = {"numba": HAVE_NUMBA}
for method, n in (("exact", 14), ("auto", 14), ("greedy", 400), ("anneal", 400)):
    plan = solve(scattered(n), method, time_limit_s=0.05)
    out[method] = [plan.stats["status"], plan.feasible]
print(json.dumps(out))
"""


def test_pure_python_honours_the_limit() -> None:
    root = Path(__file__).parent.parent
    out = run_pure_python(PURE_SCRIPT, str(root), timeout_s=300)
    assert out.pop("numba") is False
    for method, (status, feasible) in out.items():
        assert status == "time_limit" and feasible, method
