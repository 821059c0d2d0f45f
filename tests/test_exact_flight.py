"""exact and brute under flight timing: the kernels time and cost legs and stops with the
flight model, so their plans are optimal under it and their figures are the evaluator's."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tests.strategies import problems
from tests.test_start_state import started
from uavplan.errors import ProblemError
from uavplan.flight.planning import solve_judged, with_timing
from uavplan.problem import Problem, load_problem
from uavplan.schedule import Plan, evaluate
from uavplan.solvers import brute, exact
from uavplan.tolerances import ENERGY_TIE_WH

PAPER = Path(__file__).resolve().parents[1] / "benchmarks" / "paper"
FIRMWARES = ("ardupilot", "px4")


def fly_nowhere(problem: Problem) -> Plan:
    """The plan that visits nothing at its cheapest level: an incumbent that bounds nothing,
    so the DP alone finds the optimum (whatever the heuristics do under flight timing)."""
    levels = [float(v) for v in problem.drone.speed_levels_ms]
    return min((evaluate(problem, [], [v]) for v in levels), key=lambda p: p.energy_wh)


def objective(plan: Plan) -> tuple[int, int, float]:
    return plan.missed, len(plan.skipped), plan.energy_wh


def no_worse(a: Plan, b: Plan) -> bool:
    """Whether ``a``'s objective is no worse than ``b``'s (energies within the tie slack)."""
    (ma, sa, ea), (mb, sb, eb) = objective(a), objective(b)
    if (ma, sa) != (mb, sb):
        return (ma, sa) < (mb, sb)
    return ea <= eb + ENERGY_TIE_WH


def same_optimum(a: Plan, b: Plan) -> bool:
    return no_worse(a, b) and no_worse(b, a)


def exact_flight(problem: Problem, incumbent: Plan | None = None) -> Plan:
    plan = exact.solve(problem, incumbent=incumbent or fly_nowhere(problem), time_limit_s=60)
    assert plan.stats["status"] == "optimal"
    assert plan.feasible and plan.problem.timing == "flight"
    return plan


def flown(problem: Problem, firmware: str) -> Problem:
    """``problem`` under flight timing; a drawn problem whose battery the take-off and landing
    alone would empty is rejected (validation refuses it, rightly)."""
    try:
        return with_timing(problem, "flight", firmware)
    except ProblemError:
        assume(False)
        raise


@settings(max_examples=40, deadline=None)
@given(problems(max_n=7), st.sampled_from(FIRMWARES))
def test_exact_equals_brute_under_flight_timing(problem: Problem, firmware: str) -> None:
    """On random small instances (pickups, service hovers, tight deadlines, short charges)
    exact's optimum is brute force's; both plans are feasible under flight timing and
    :func:`~uavplan.solvers.base.plan_from_levels` accepted each kernel's own figures."""
    p = flown(problem, firmware)
    best = brute.solve(p, time_limit_s=120)
    assert best.stats["completed"] and best.feasible
    got = exact_flight(p)
    assert same_optimum(got, best), (objective(got), objective(best))
    # the kernel's plan, judged again from its order and speeds, has the same figures
    again = evaluate(p, list(got.order), list(got.speeds_ms))
    assert objective(again) == objective(got)


@pytest.mark.parametrize(
    ("instance", "firmware"),
    [
        ("n08/H_A2", "ardupilot"),
        ("n08/L_C2", "px4"),
        ("n09/M_A1", "px4"),
        ("n09/H_C3", "ardupilot"),
    ],
)
def test_exact_equals_brute_under_flight_timing_at_n8_and_9(instance: str, firmware: str) -> None:
    p = with_timing(load_problem(PAPER / f"{instance}.json"), "flight", firmware)
    best = brute.solve(p, time_limit_s=300)
    assert best.stats["completed"]
    assert same_optimum(exact_flight(p), best)


@settings(max_examples=10, deadline=None)
@given(
    problems(min_n=4, max_n=8), st.sampled_from(FIRMWARES), st.sampled_from(["greedy", "anneal"])
)
def test_exact_under_flight_never_worse_than_a_heuristic(
    problem: Problem, firmware: str, method: str
) -> None:
    """Seeded with a heuristic's plan feasible under flight timing (or with nothing), exact
    returns a plan no worse than it, and the same optimum either way."""
    p = flown(problem, firmware)
    heuristic = solve_judged(p, method, time_limit_s=5.0)
    assume(heuristic.feasible)  # the cruise-then-repair path may find nothing that fits
    seeded = exact_flight(p, incumbent=heuristic)
    assert no_worse(seeded, heuristic)
    assert same_optimum(seeded, exact_flight(p))


def test_cruise_plans_are_not_flight_plans() -> None:
    """The flight optimum differs from the cruise one's figures: the kernels do use the
    flight model (the take-off, ramps, holds and landing cost energy)."""
    p = load_problem(PAPER / "n07" / "M_A1.json")
    cruise = exact.solve(p, incumbent=fly_nowhere(p))
    flight = exact_flight(with_timing(p, "flight", "ardupilot"))
    assert flight.energy_wh != cruise.energy_wh
    assert cruise.problem.timing == "cruise"


PURE_SCRIPT = """
import json, sys
import uavplan
from uavplan._jit import HAVE_NUMBA
from uavplan.flight.planning import with_timing
from uavplan.schedule import evaluate
from uavplan.solvers import brute, exact
out = {"numba": HAVE_NUMBA}
for fw in ("ardupilot", "px4"):
    p = with_timing(uavplan.load_problem(sys.argv[1]), "flight", fw)
    levels = [float(v) for v in p.drone.speed_levels_ms]
    inc = min((evaluate(p, [], [v]) for v in levels), key=lambda q: q.energy_wh)
    for name, plan in (("exact", exact.solve(p, incumbent=inc)), ("brute", brute.solve(p))):
        out[fw + name] = [list(plan.order), list(plan.speeds_ms), plan.energy_wh]
print(json.dumps(out))
"""


def test_pure_python_matches_compiled_under_flight_timing() -> None:
    from tests.helpers import EXAMPLES, run_pure_python

    f = EXAMPLES / "five_stops_local.json"
    pure = run_pure_python(PURE_SCRIPT, f)
    assert pure["numba"] is False
    for fw in FIRMWARES:
        p = with_timing(load_problem(f), "flight", fw)
        for name, plan in (("exact", exact_flight(p)), ("brute", brute.solve(p))):
            order, speeds, energy = pure[fw + name]
            assert (order, speeds) == (list(plan.order), list(plan.speeds_ms)), (fw, name)
            assert energy == pytest.approx(plan.energy_wh, rel=1e-12), (fw, name)


@settings(max_examples=20, deadline=None)
@given(st.data(), st.sampled_from(FIRMWARES))
def test_exact_equals_brute_under_flight_timing_from_a_start_state(
    data: st.DataObject, firmware: str
) -> None:
    """In the air already (no take-off; the first leg from the start position; deadlines on
    the start's clock), exact's optimum is still brute force's."""
    try:
        p = with_timing(data.draw(started(max_n=6)), "flight", firmware)
    except ValueError:  # the start does not leave the way home under flight timing
        assume(False)
        raise
    best = brute.solve(p, time_limit_s=120)
    assume(best.feasible)
    assert same_optimum(exact_flight(p), best)
