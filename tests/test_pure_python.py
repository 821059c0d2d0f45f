"""The pure-Python path (no numba) gives the same plans as the compiled kernels."""

from __future__ import annotations

import pytest

import uavplan
from tests.helpers import EXAMPLES, run_pure_python

SCRIPT = """
import json, sys
import uavplan
from uavplan._jit import HAVE_NUMBA
p = uavplan.load_problem(sys.argv[1])
out = {"numba": HAVE_NUMBA}
for m in ("greedy", "anneal", "exact", "brute"):
    opts = {"iterations": 400} if m == "anneal" else {}
    plan = uavplan.solve(p, m, time_limit_s=120, seed=4, **opts)
    out[m] = [list(plan.order), list(plan.speeds_ms), plan.energy_wh, plan.optimal]
print(json.dumps(out))
"""


def test_pure_python_matches_compiled() -> None:
    f = str(EXAMPLES / "five_stops_local.json")
    pure = run_pure_python(SCRIPT, f)
    assert pure["numba"] is False
    p = uavplan.load_problem(f)
    for m in ("greedy", "anneal", "exact", "brute"):
        opts = {"iterations": 400} if m == "anneal" else {}
        plan = uavplan.solve(p, m, time_limit_s=120, seed=4, **opts)
        order, speeds, energy, optimal = pure[m]
        assert (order, speeds, optimal) == (list(plan.order), list(plan.speeds_ms), plan.optimal), m
        # libm and LLVM may differ in the last bit of pow/sqrt
        assert energy == pytest.approx(plan.energy_wh, rel=1e-12), m
