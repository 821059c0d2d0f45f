"""``benchmarks/exact_phases.py``: its phases are the calls ``exact.solve`` makes, in order,
and they give exact's plan (the script stops when they do not)."""

from __future__ import annotations

import json
from pathlib import Path
from types import ModuleType

import pytest

from tests.helpers import benchmark_script
from uavplan.problem import problem_from_dict

ROOT = Path(__file__).resolve().parents[1]


def script() -> ModuleType:
    """The benchmark script, loaded as a module."""
    return benchmark_script("exact_phases")


@pytest.mark.parametrize("name", ["n05/M_A1", "n08/H_C1", "n10/M_A1"])
def test_the_phases_give_exact_plan_and_every_phase_is_timed(name: str) -> None:
    mod = script()
    problem = problem_from_dict(
        json.loads((ROOT / "benchmarks" / "paper" / f"{name}.json").read_text())
    )
    out = mod.phases_of(problem, 1)
    assert set(mod.PHASES) | {"exact.solve", "greedy"} == set(out)
    assert all(v >= 0.0 for v in out.values())
    assert out["DP kernel"] > 0.0 and out["greedy kernel"] > 0.0
    searched = problem.n > 7  # exact's incumbent is greedy's plan alone up to n = 7
    assert (out["ils tables"] > 0.0) == searched
    if not searched:  # (the search less its tables may round to 0 in one run)
        assert out["ils search"] == 0.0
