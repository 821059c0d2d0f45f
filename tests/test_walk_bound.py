"""``benchmarks/walk_bound.py``: the load-tracking walk bound is never above a completion,
is non-decreasing in the stop count, and is a real fraction of what a flight spends."""

from __future__ import annotations

import json
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.helpers import assert_stops_with_one_line, benchmark_script
from tests.test_exact_bounded_bounds import completion_wh, instance
from uavplan.problem import problem_from_dict
from uavplan.solvers import exact
from uavplan.solvers.base import arrays

ROOT = Path(__file__).resolve().parents[1]


def script() -> ModuleType:
    """The benchmark script, loaded as a module."""
    return benchmark_script("walk_bound")


def table(mod: ModuleType, n: int, seed: int, variant: int, skips: int) -> tuple[Any, Any]:
    """The kernel arrays of a random instance and its walk table, tuned towards the energy
    of visiting every waypoint but ``skips`` in index order."""
    a = arrays(problem_from_dict(instance(n, seed, variant)))
    target = completion_wh(a, 0, 0, list(range(1, n + 1 - skips)))
    return a, mod.walk_table(a, skips, target, 15, 0.002)


@given(
    n=st.integers(5, 9),
    seed=st.integers(0, 10_000),
    variant=st.integers(0, 2),
    skips=st.integers(0, 2),
    data=st.data(),
)
@settings(max_examples=25, deadline=None)
def test_the_walk_bound_is_below_every_completion_with_as_many_stops(
    n: int, seed: int, variant: int, skips: int, data: st.DataObject
) -> None:
    mod = script()
    a, walks = table(mod, n, seed, variant, skips)
    f1, pi, pu = walks
    assert f1.shape[:2] == (n + 1, n + 1) and (pi >= 0).all() and pi[0] == 0.0
    assert pu[0] == 0 and (pu >= 0).all()
    visited = data.draw(st.lists(st.integers(1, n), min_size=1, max_size=n - 1, unique=True))
    s = 0
    for q in visited:
        s |= 1 << (q - 1)
    node = visited[-1]
    left = [q for q in range(1, n + 1) if not (s >> (q - 1)) & 1]
    nu = len(left)
    bound = mod.walk_bounds(walks, s, node, nu)
    low = max(nu - mod.SKIPS, 1)
    assert all(bound[k] <= bound[k + 1] for k in range(low, nu))  # non-decreasing
    assert (bound[:low] == 0.0).all()
    for _ in range(5):
        k = data.draw(st.integers(low, nu))
        stops = data.draw(st.permutations(left))[:k]
        assert bound[k] <= completion_wh(a, s, node, stops) + 1e-12


@given(
    n=st.integers(5, 9),
    seed=st.integers(0, 10_000),
    variant=st.integers(0, 2),
    data=st.data(),
)
@settings(max_examples=20, deadline=None)
def test_a_states_own_table_is_below_every_completion_of_it(
    n: int, seed: int, variant: int, data: st.DataObject
) -> None:
    mod = script()
    a = arrays(problem_from_dict(instance(n, seed, variant)))
    visited = data.draw(st.lists(st.integers(1, n), min_size=1, max_size=n - 1, unique=True))
    s = 0
    for q in visited:
        s |= 1 << (q - 1)
    node = visited[-1]
    left = [q for q in range(1, n + 1) if not (s >> (q - 1)) & 1]
    target = completion_wh(a, s, node, left)
    walks, count = mod.state_table(a, s, node, target, 10, 0.002)
    assert count == len(left)
    bound = mod.walk_bounds(walks, 0, 0, count)  # its own numbering: nothing visited
    for _ in range(5):
        k = data.draw(st.integers(max(count - mod.SKIPS, 1), count))
        stops = data.draw(st.permutations(left))[:k]
        assert bound[k] <= completion_wh(a, s, node, stops) + 1e-12


@pytest.mark.parametrize("name", ["n10/M_A2", "n10/H_C1", "n09/L_A1"])
def test_the_bound_is_a_real_fraction_of_the_optimum(name: str) -> None:
    # from the optimum's first stop: the walk bound on the stops it still makes is well
    # above 0 (a bound of 0 would pass the test above) and at most what it spends
    mod = script()
    problem = problem_from_dict(
        json.loads((ROOT / "benchmarks" / "paper" / f"{name}.json").read_text())
    )
    plan = exact.solve(problem)
    a = arrays(problem)
    walks = mod.walk_table(a, len(plan.skipped), plan.energy_wh, 15, 0.002)
    node = 1 + [w.id for w in problem.waypoints].index(plan.order[0])
    real = plan.energy_wh - plan.legs[0].energy_wh - plan.legs[0].hover_energy_wh
    bound = mod.walk_bounds(walks, 1 << (node - 1), node, problem.n - 1)[len(plan.order) - 1]
    assert 0.7 * real < bound <= real


def test_both_measurements_run_on_a_paper_instance(capsys: pytest.CaptureFixture[str]) -> None:
    mod = script()
    mod.main(
        ["--suite", "paper", "--sizes", "10", "--only", "M_A2", "--layer", "3", "--per-state", "2"]
    )
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("n10/M_A2: along the optimum, bound / energy still spent")
    head = out[0].split("kernel ")[1].split(";")[0]
    kernel, walks = (float(x) for x in head.split(", with the walks "))
    assert 0 < kernel <= walks <= 1.0 + 1e-9  # the larger of two bounds, below the real
    assert out[1].startswith("  layer 3: ") and "states" in out[1]
    kept = out[1].split("the battery paying for more stops): ")[1]
    skips = int(kept.split(" %")[0])
    misses = int(kept.split("on the miss bound alone: ")[1].split(" %")[0])
    lifted = int(kept.split("of the others ")[1].split()[0])
    assert 0 <= skips + misses <= 100 and 0 <= lifted <= 100
    own = out[2].split("quantiles 0.1-0.9: ")[1].split(";")[0].split()
    assert out[2].startswith("  layer 3, each state's own table (2 states)")
    assert len(own) == 5 and all(float(x) >= 1.0 for x in own)  # never below the kernel's


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--sizes", "ten"], "--sizes: not a comma-separated list of integers"),
        (["--layer", "0"], "--layer and --steps: must be at least 1"),
        (["--unit", "0"], "--unit: must be in (0, 0.1] kg"),
        (["--time-limit", "0"], "--time-limit: must be > 0 s"),
        (["--only", "nothing"], "--only: no instance of those sizes has such a name"),
    ],
)
def test_bad_arguments_stop_with_one_line(args: list[str], message: str) -> None:
    mod = script()
    assert_stops_with_one_line(lambda: mod.main(args), message)
