"""Iterated local search under flight timing: feasible plans whose kernel figures are the
evaluator's, reproducible from the seed, the same without numba; and the bounded exact kernel
refusing flight timing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import uavplan
from tests.helpers import EXAMPLES, assert_consistent, run_pure_python
from tests.strategies import problems
from uavplan.errors import OptionError
from uavplan.flight.planning import with_timing
from uavplan.problem import Problem
from uavplan.schedule import evaluate
from uavplan.solvers import exact, ils
from uavplan.solvers._kernels.ils import ils_kernel
from uavplan.solvers._kernels.ils_tables import timing_mode
from uavplan.solvers.base import arrays

PAPER = Path(__file__).parent.parent / "benchmarks" / "paper"
FIRMWARES = ("ardupilot", "px4")
EVALUATIONS = 20_000
LIMIT_S = 600.0
"""Time limit (s) far above the search's time, compilation included: the budget stops it."""


def flight(problem: Problem, firmware: str) -> Problem:
    """``problem`` under flight timing with ``firmware``'s parameters."""
    return with_timing(problem, "flight", firmware)


def nothing(problem: Problem) -> tuple[int, int, float]:
    """Objective of the plan that visits nothing."""
    return ils.nothing_plan(problem).objective


def kernel_figures(problem: Problem, seed: int) -> tuple[list[int], list[float], tuple]:
    """The kernel's own order, speeds and claimed (misses, skipped, energy Wh), started
    from nothing visited."""
    a = arrays(problem)
    n = problem.n
    perm0 = np.arange(n, dtype=np.int64)
    lvl0 = np.zeros(n + 1, dtype=np.int64)
    perm, nv, lvl, m, s, e, *_ = ils_kernel(a, perm0, 0, lvl0, 4000, seed, 0.0, timing_mode(a))
    speeds = [float(a.levels_ms[k]) for k in lvl[: nv + 1]]
    return [int(i) for i in perm[:nv]], speeds, (int(m), int(s), float(e))


@pytest.mark.parametrize("firmware", FIRMWARES)
@pytest.mark.parametrize("name", ["n08/H_C3", "n08/L_A2", "n10/H_C2", "n10/M_A1"])
def test_paper_plans_are_feasible_and_consistent(name: str, firmware: str) -> None:
    p = flight(uavplan.load_problem(PAPER / f"{name}.json"), firmware)
    plan = uavplan.solve(p, "ils", seed=0, evaluations=EVALUATIONS, time_limit_s=LIMIT_S)
    assert plan.problem.timing == "flight"
    assert plan.method == "ils" and not plan.optimal
    assert_consistent(p, plan)
    assert plan.objective <= nothing(p)
    assert plan.stats["status"] == "complete"
    assert plan.stats["evaluations"] >= EVALUATIONS  # the budget, not the clock, stopped it


@pytest.mark.parametrize("firmware", FIRMWARES)
def test_kernel_claims_the_evaluators_figures(firmware: str) -> None:
    p = flight(uavplan.load_problem(PAPER / "n10" / "H_C2.json"), firmware)
    order, speeds, (m, s, e) = kernel_figures(p, seed=3)
    judged = evaluate(p, order, speeds)
    assert judged.feasible, judged.violations
    assert (m, s) == (judged.missed, len(judged.skipped))
    assert e == pytest.approx(judged.energy_wh, rel=1e-12)
    assert len(order) > 0  # from nothing visited, the search found stops worth flying


@settings(
    max_examples=12,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(problems(max_n=6), st.sampled_from(FIRMWARES), st.integers(0, 10))
def test_random_plans_are_feasible_and_consistent(p: Problem, firmware: str, seed: int) -> None:
    q = flight(p, firmware)
    plan = uavplan.solve(q, "ils", seed=seed, evaluations=3000, time_limit_s=LIMIT_S)
    assert_consistent(q, plan)
    assert plan.objective <= nothing(q)


@pytest.mark.parametrize("firmware", FIRMWARES)
def test_same_seed_same_plan(firmware: str) -> None:
    p = flight(uavplan.load_problem(PAPER / "n10" / "M_A1.json"), firmware)
    a = uavplan.solve(p, "ils", seed=7, evaluations=EVALUATIONS, time_limit_s=LIMIT_S)
    b = uavplan.solve(p, "ils", seed=7, evaluations=EVALUATIONS, time_limit_s=LIMIT_S)
    assert (a.order, a.speeds_ms, a.energy_wh) == (b.order, b.speeds_ms, b.energy_wh)
    assert a.stats["evaluations"] == b.stats["evaluations"]
    assert a.stats["kicks"] == b.stats["kicks"]


SCRIPT = """
import json, sys
import uavplan
from uavplan._jit import HAVE_NUMBA
from uavplan.flight.planning import with_timing
out = {"numba": HAVE_NUMBA}
for fw in ("ardupilot", "px4"):
    p = with_timing(uavplan.load_problem(sys.argv[1]), "flight", fw)
    plan = uavplan.solve(p, "ils", seed=2, evaluations=1500, time_limit_s=600)
    out[fw] = [list(plan.order), list(plan.speeds_ms), plan.energy_wh, plan.stats["kicks"]]
print(json.dumps(out))
"""


def test_pure_python_matches_compiled_under_flight_timing() -> None:
    f = str(EXAMPLES / "five_stops_local.json")
    pure = run_pure_python(SCRIPT, f)
    assert pure["numba"] is False
    for fw in FIRMWARES:
        p = flight(uavplan.load_problem(f), fw)
        plan = uavplan.solve(p, "ils", seed=2, evaluations=1500, time_limit_s=LIMIT_S)
        order, speeds, energy, kicks = pure[fw]
        assert (order, speeds, kicks) == (
            list(plan.order),
            list(plan.speeds_ms),
            plan.stats["kicks"],
        )
        # libm and LLVM may differ in the last bit of pow/sqrt
        assert energy == pytest.approx(plan.energy_wh, rel=1e-12), fw


def test_bounded_exact_kernel_refuses_flight_timing() -> None:
    p = flight(uavplan.load_problem(PAPER / "n05" / "H_A1.json"), "ardupilot")
    with pytest.raises(OptionError, match=r"^kernel: ") as info:
        exact.solve(p, kernel="bounded")
    assert "\n" not in str(info.value)
    cruise = exact.solve(p.replace(timing="cruise"), kernel="bounded")
    assert cruise.optimal
