"""The bounded kernel with its layers grown in parts on threads: the kernel's plan bit for
bit, the same result for any number of threads, and a clear error for a bad count."""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings

from tests.conftest import problems
from tests.helpers import assert_consistent
from uavplan.errors import OptionError
from uavplan.problem import Problem, problem_from_dict
from uavplan.solvers import exact
from uavplan.solvers._kernels.exact_bounded import exact_bounded_kernel
from uavplan.solvers.base import arrays
from uavplan.solvers.exact_chunks import CHUNKS, cuts, solve_in_chunks

SCALING = Path(__file__).resolve().parents[1] / "benchmarks" / "scaling"


def kernel_bound(problem: Problem) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
    """The kernel arrays and exact's default bound (incumbent, time, label cap)."""
    a = arrays(problem)
    inc = exact.default_incumbent(problem, a, seed=0, time_limit_s=60.0)
    return a[:10], (inc.missed, len(inc.skipped), inc.energy_wh, 120.0, exact.MAX_LABELS)


def result_key(r: tuple[Any, ...]) -> tuple[Any, ...]:
    """Status, order, levels and objective of a kernel result (its order and levels cut to
    the waypoints flown)."""
    status, order, nv, lvl, m, s, e = r[:7]
    nv = int(nv)
    return (
        int(status),
        np.asarray(order)[:nv].tolist(),
        np.asarray(lvl)[: nv + 1].tolist(),
        int(m),
        int(s),
        repr(float(e)),
    )


@settings(max_examples=40, deadline=None)
@given(problems(max_n=9, min_n=4))
def test_every_layer_in_parts_gives_the_kernels_plan(problem: Problem) -> None:
    """Every layer with two visited sets or more cut into parts (no label threshold), on one
    thread and on two: the kernel's status, order, speed levels and objective (its repr)."""
    a, bound = kernel_bound(problem)
    whole = exact_bounded_kernel(*a, *bound)
    for threads in (1, 2):
        parts = solve_in_chunks(a, bound, threads=threads, min_labels=0)
        assert result_key(parts) == result_key(whole)
        assert int(parts[7]) >= 1


@pytest.mark.parametrize("name", ["base_M_A1", "base_M_C2", "pickup_M_A1"])
def test_exact_in_parts_matches_the_kernel_at_n20(name: str) -> None:
    """On scaling instances at n = 20 (where exact.solve grows its large layers in parts):
    the plan of the whole kernel, with the same labels; feasible and as evaluated."""
    problem = problem_from_dict(json.loads((SCALING / "n020" / f"{name}.json").read_text()))
    assert problem.n >= exact.CHUNKED_MIN_N
    a, bound = kernel_bound(problem)
    whole = exact_bounded_kernel(*a, *bound)
    plan = exact.solve(problem, time_limit_s=120.0, threads=2)
    assert plan.optimal and plan.stats["threads"] == 2
    assert_consistent(problem, plan)
    one = exact.solve(problem, time_limit_s=120.0, threads=1)
    for key in ("labels_stored", "labels_created", "status"):
        assert one.stats[key] == plan.stats[key]
    assert (list(one.order), list(one.speeds_ms), repr(one.energy_wh)) == (
        list(plan.order),
        list(plan.speeds_ms),
        repr(plan.energy_wh),
    )
    parts = solve_in_chunks(a, bound, threads=2)
    assert result_key(parts) == result_key(whole)
    assert int(parts[7]) == int(whole[7])  # the same labels stored here


def test_label_cap_stops_the_parts_with_a_feasible_plan() -> None:
    """A label cap far below what n = 20 needs stops the solve as the cap says, with a plan
    that is feasible and as evaluated, and no more labels than the cap."""
    problem = problem_from_dict(json.loads((SCALING / "n020" / "base_M_A1.json").read_text()))
    plan = exact.solve(problem, time_limit_s=120.0, max_labels=3000, threads=2)
    assert plan.stats["status"] == "label_limit"
    assert plan.stats["labels_stored"] <= 3000
    assert_consistent(problem, plan)


def test_cuts_split_by_labels() -> None:
    """Runs of whole groups with about as many labels each, none empty, covering all."""
    st_cnt = np.array([5, 1, 1, 1, 1, 1, 10, 1, 1, 1, 1, 1], dtype=np.int64)
    g_first = np.array([0, 1, 2, 4, 6, 7, 9, 12], dtype=np.int64)  # 7 groups
    out = cuts(st_cnt, g_first, 3)
    assert out[0] == 0 and out[-1] == 7
    assert all(b > a for a, b in itertools.pairwise(out))
    sizes = [int(st_cnt[g_first[a] : g_first[b]].sum()) for a, b in itertools.pairwise(out)]
    assert sum(sizes) == int(st_cnt.sum())
    assert len(out) - 1 <= 3
    assert max(sizes) <= 12  # the 10-label state's group (11 labels) and at most one more
    assert len(cuts(st_cnt, g_first, CHUNKS)) - 1 <= CHUNKS


def test_numpy_integer_thread_count_is_accepted() -> None:
    problem = problem_from_dict(json.loads((SCALING / "n020" / "base_M_A1.json").read_text()))
    plan = exact.solve(problem, threads=np.int64(2))  # type: ignore[arg-type]
    assert plan.optimal and plan.stats["threads"] == 2 and type(plan.stats["threads"]) is int


@pytest.mark.parametrize("bad", [0, -1, 65, True, 2.0, "2"])
def test_bad_thread_count_is_an_option_error(bad: object) -> None:
    problem = problem_from_dict(json.loads((SCALING / "n012" / "base_M_A1.json").read_text()))
    with pytest.raises(OptionError, match="threads: must be an integer in"):
        exact.solve(problem, threads=bad)


def test_parts_are_really_joined() -> None:
    """On a problem whose layers hold several visited sets, the layers in parts go through
    the join (not only the whole-layer path) and give the kernel's plan."""
    from unittest import mock

    from uavplan.bench.generate import random_instance
    from uavplan.solvers import exact_chunks

    problem = problem_from_dict(random_instance(10, 1004))
    a, bound = kernel_bound(problem)
    whole = exact_bounded_kernel(*a, *bound)
    with mock.patch.object(exact_chunks, "joined", wraps=exact_chunks.joined) as spy:
        parts = solve_in_chunks(a, bound, threads=2, min_labels=0)
    assert spy.call_count >= 2
    assert result_key(parts) == result_key(whole)
