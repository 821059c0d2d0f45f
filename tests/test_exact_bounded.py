"""The bounded exact kernel: the same plan as the layered one, bit for bit, and never worse
than the heuristics."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings

from tests.conftest import problems
from uavplan.bench.generate import random_instance
from uavplan.problem import Problem, problem_from_dict
from uavplan.schedule import Plan
from uavplan.solvers import anneal, exact, greedy, ils
from uavplan.tolerances import ENERGY_TIE_WH


def fingerprint(plan: Plan) -> tuple[object, ...]:
    """What must agree bit for bit: order, speeds, misses, skips and energy."""
    return (
        tuple(plan.order),
        tuple(plan.speeds_ms),
        plan.missed,
        tuple(plan.skipped),
        plan.energy_wh,
        plan.optimal,
    )


def both(problem: Problem, incumbent: Plan) -> tuple[Plan, Plan]:
    """The layered and the bounded kernel's plans from the same incumbent."""
    kw = {"incumbent": incumbent, "time_limit_s": 120.0}
    return exact.solve(problem, kernel="layered", **kw), exact.solve(
        problem, kernel="bounded", **kw
    )


@pytest.mark.parametrize(("n", "seed"), [(12, 1000), (12, 1001), (13, 1002), (14, 1003)])
def test_bounded_matches_layered_bit_for_bit(n: int, seed: int) -> None:
    problem = problem_from_dict(random_instance(n, seed))
    for inc in (anneal.solve(problem, iterations=200), ils.solve(problem, evaluations=20_000)):
        layered, bounded = both(problem, inc)
        assert layered.optimal
        assert fingerprint(bounded) == fingerprint(layered)
        assert bounded.stats["labels_stored"] <= layered.stats["labels_stored"]


SCALING = Path(__file__).resolve().parents[1] / "benchmarks" / "scaling"


@pytest.mark.parametrize(
    "path",
    sorted((SCALING / "n012").glob("*.json")) + sorted((SCALING / "n015").glob("*.json")),
    ids=lambda p: f"{p.parent.name}/{p.stem}",
)
def test_bounded_matches_layered_on_the_scaling_suite(path: Path) -> None:
    """Bit for bit on the scaling suite's n = 12 and 15 instances (base, pickups, service),
    from exact's default incumbent and from ils's: the same order, speeds and energy (its
    repr), with no more labels stored."""
    problem = problem_from_dict(json.loads(path.read_text()))
    for inc in (None, ils.solve(problem)):
        kw = {"incumbent": inc, "time_limit_s": 120.0}
        layered = exact.solve(problem, kernel="layered", **kw)
        bounded = exact.solve(problem, kernel="bounded", **kw)
        assert layered.optimal
        assert bounded.optimal
        assert (list(bounded.order), list(bounded.speeds_ms), repr(bounded.energy_wh)) == (
            list(layered.order),
            list(layered.speeds_ms),
            repr(layered.energy_wh),
        )
        assert fingerprint(bounded) == fingerprint(layered)
        assert bounded.stats["labels_stored"] <= layered.stats["labels_stored"]


def test_bounded_matches_layered_with_pickups_and_service() -> None:
    doc = random_instance(12, 2024)
    for i, wp in enumerate(doc["waypoints"]):
        wp["service_s"] = 5.0 + 3.0 * (i % 4)
        if i % 4 == 1:
            wp["payload_kg"] = -wp["payload_kg"]
    problem = problem_from_dict(doc)
    layered, bounded = both(problem, anneal.solve(problem, iterations=300))
    assert fingerprint(bounded) == fingerprint(layered)


@given(problems(max_n=7, min_n=1))
@settings(max_examples=30, deadline=None)
def test_bounded_never_worse_than_the_heuristics(problem: Problem) -> None:
    plan = exact.solve(problem, kernel="bounded", time_limit_s=30.0)
    layered = exact.solve(problem, kernel="layered", time_limit_s=30.0)
    assert plan.optimal
    assert fingerprint(plan) == fingerprint(layered)
    for other in (anneal.solve(problem, seed=2), ils.solve(problem, seed=2)):
        # no heuristic plan is strictly better (energies within the tie slack are equal)
        m, s, e = plan.objective
        assert (m, s) <= other.objective[:2]
        if (m, s) == other.objective[:2]:
            assert e <= other.energy_wh + ENERGY_TIE_WH


def test_unknown_kernel_is_refused() -> None:
    problem = problem_from_dict(random_instance(4, 1))
    with pytest.raises(ValueError, match="kernel"):
        exact.solve(problem, kernel="nope")


PURE = """
import json, sys
from uavplan.bench.generate import random_instance
from uavplan.problem import problem_from_dict
from uavplan.solvers import exact
from uavplan._jit import HAVE_NUMBA
p = problem_from_dict(random_instance(7, 5))
out = [HAVE_NUMBA]
for kernel in ("layered", "bounded"):
    plan = exact.solve(p, kernel=kernel, time_limit_s=120)
    out.append([list(plan.order), list(plan.speeds_ms), plan.energy_wh, plan.optimal])
print(json.dumps(out))
"""


def test_bounded_kernel_runs_as_pure_python() -> None:
    env = dict(os.environ, UAVPLAN_PURE_PYTHON="1")
    res = subprocess.run(
        [sys.executable, "-c", PURE], capture_output=True, text=True, env=env, timeout=600,
        check=True,
    )  # fmt: skip
    numba, layered, bounded = json.loads(res.stdout)
    assert numba is False
    assert bounded == layered
    assert layered[3] is True


def test_incumbent_budget_is_a_fifth_up_to_twenty_waypoints() -> None:
    """exact's default incumbent past n = 15 is ils on a fifth of its default budget up to
    n = 20 and on all of it past; the DP proves the same optimum, bit for bit, as from ils's
    plan on the full budget."""
    for n in (16, 20):
        assert exact.incumbent_evaluations(n) == ils.default_evaluations(n) // 5
    for n in (21, 30, 40):
        assert exact.incumbent_evaluations(n) == ils.default_evaluations(n)
    problem = problem_from_dict(random_instance(17, 1017))
    plan = exact.solve(problem, time_limit_s=120.0)
    assert plan.optimal
    assert plan.stats["incumbent"] == "ils"
    assert plan.stats["kernel"] == "bounded"
    full = exact.solve(problem, incumbent=ils.solve(problem), time_limit_s=120.0)
    assert fingerprint(plan) == fingerprint(full)


def test_small_problems_take_greedy_or_a_short_search_as_incumbent() -> None:
    """Up to n = 7 exact's incumbent is greedy's plan, up to n = 15 a 20 n^2 ils search from
    it; the bounded kernel runs under cruise timing at every size, and the plan is the one
    greedy's and annealing's incumbents lead to, bit for bit."""
    assert [exact.incumbent_evaluations(n) for n in (1, 7, 8, 10, 15)] == [0, 0, 1280, 2000, 4500]
    for n, seed, method in ((6, 3, "greedy"), (10, 1010, "ils"), (13, 1013, "ils")):
        problem = problem_from_dict(random_instance(n, seed))
        plan = exact.solve(problem, time_limit_s=120.0)
        assert plan.optimal and plan.stats["kernel"] == "bounded"
        assert plan.stats["incumbent"] == method
        for inc in (greedy.solve(problem), anneal.solve(problem)):
            other = exact.solve(problem, incumbent=inc, time_limit_s=120.0, kernel="layered")
            assert fingerprint(other) == fingerprint(plan)


def test_auto_starts_from_exacts_incumbent_unless_told_to_anneal() -> None:
    """``auto`` up to n = 20 is exact from exact's own incumbent; ``iterations`` (up to
    n = 15) makes an annealing run of that many the incumbent instead: the same plan."""
    from uavplan.solvers import solve

    problem = problem_from_dict(random_instance(11, 1111))
    plain = solve(problem, "auto", time_limit_s=120.0)
    assert plain.method == "auto/exact" and plain.optimal
    assert plain.stats["incumbent"] == "ils"
    assert fingerprint(plain) == fingerprint(exact.solve(problem, time_limit_s=120.0))
    told = solve(problem, "auto", time_limit_s=120.0, iterations=800)
    assert told.stats["incumbent"] == "anneal" and told.optimal
    assert fingerprint(told) == fingerprint(plain)


def test_a_trail_grown_many_times_gives_the_layered_plan_and_a_cap_stops_it() -> None:
    # from an incumbent that prunes nothing (all skipped, no energy bound) the bounded kernel
    # stores far more labels than its trail starts with, so the trail is grown several
    # times; the plan is still the layered kernel's, bit for bit; and a cap between the
    # start and what it stores stops it by the label limit with no more labels than the cap
    from uavplan.solvers._kernels.exact import STOPPED_BY_LABELS, exact_kernel
    from uavplan.solvers._kernels.exact_bounded import TRAIL_START, exact_bounded_kernel
    from uavplan.solvers.base import arrays

    root = Path(__file__).resolve().parents[1] / "benchmarks" / "scaling" / "n015"
    problem = problem_from_dict(json.loads((root / "base_M_A1.json").read_text()))
    a = arrays(problem)
    weak = (problem.n, problem.n, 1e9, 120.0)
    got = exact_bounded_kernel(*a[:10], *weak, exact.MAX_LABELS)
    want = exact_kernel(a, *weak, exact.MAX_LABELS)
    assert got[7] > 2 * TRAIL_START  # labels stored
    assert int(got[0]) == int(want[0]) == 0  # improved on the incumbent, proven
    nv = int(got[2])
    assert nv == int(want[2]) and list(got[1][:nv]) == list(want[1][:nv])
    assert list(got[3][: nv + 1]) == list(want[3][: nv + 1])
    assert got[4:7] == want[4:7]
    cap = TRAIL_START + 1000
    stopped = exact_bounded_kernel(*a[:10], *weak, cap)
    assert int(stopped[0]) == STOPPED_BY_LABELS and 0 < stopped[7] <= cap
