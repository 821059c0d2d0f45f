"""``benchmarks/exact_layers.py``: the bounded kernel's layers, counted from its own compiled
layer loop, add up to the kernel's totals and lead to exact's plan."""

from __future__ import annotations

import json
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from tests.helpers import assert_stops_with_one_line, benchmark_script
from uavplan.problem import problem_from_dict
from uavplan.solvers import exact

ROOT = Path(__file__).resolve().parents[1]


def script() -> ModuleType:
    """The benchmark script, loaded as a module."""
    return benchmark_script("exact_layers")


def paper(name: str, **changes: Any) -> Any:
    """A problem of the paper suite, e.g. ``n10/M_A2``, with top-level fields changed."""
    doc = json.loads((ROOT / "benchmarks" / "paper" / f"{name}.json").read_text())
    return problem_from_dict({**doc, **changes})


@pytest.mark.parametrize("name", ["n10/M_A2", "n09/H_C1"])
def test_the_layers_add_up_to_the_kernel_and_reach_exacts_plan(name: str) -> None:
    mod = script()
    problem = paper(name)
    c = mod.census(problem, 30.0)
    mod.check(c)  # the loop's objective and totals are the kernel's
    layers = c["layers"]
    assert [r["k"] for r in layers] == list(range(1, len(layers) + 1))
    assert 1 + sum(r["stored"] for r in layers) == c["stored"] == c["kernel"][3]
    assert sum(r["created"] for r in layers) == c["created"] == c["kernel"][4]
    for r in layers:
        assert r["sets"] <= r["states"] <= r["stored"] <= r["created"]
        assert 0 <= r["no_miss"] <= r["stored"]
        assert (r["most"] >= 1) == (r["states"] > 0)
    plan = exact.solve(problem, time_limit_s=30.0)
    assert c["best"][:2] == (plan.missed, len(plan.skipped))
    assert c["best"][2] == pytest.approx(plan.energy_wh, rel=1e-9)
    text = mod.report(c).splitlines()
    assert text[0] == problem.name and len(text) == 2 + len(layers) + 2
    assert text[-2].startswith("labels per state ") and f"(k <= {problem.n // 2})" in text[-2]
    assert "(proven)" in text[-1]


def test_a_loop_that_drifts_from_the_kernel_stops_with_one_line() -> None:
    mod = script()
    c = {"name": "x", "status": 0, "kernel_status": 1, "best": (1, 0, 2.0), "stored": 5,
         "created": 9, "kernel": (1, 0, 2.0, 6, 9)}  # fmt: skip
    with pytest.raises(SystemExit) as stop:
        mod.check(c)
    assert str(stop.value).startswith("x: the layer loop gave (1, 0, 2.0, 5, 9)")
    assert "\n" not in str(stop.value)
    mod.check({**c, "stored": 6})
    mod.check({**c, "status": 2})  # cut short: not compared


def test_a_layer_line_reads_under_the_header() -> None:
    mod = script()
    row = {"k": 7, "created": 1000, "stored": 40, "states": 32, "sets": 10, "most": 3,
           "no_miss": 30, "wall_s": 0.5}  # fmt: skip
    line = mod.layer_row(row)
    assert line.split() == ["7", "1000", "40", "32", "10", "1.25", "3", "75.0%", "0.50"]
    assert len(line) == len(mod.HEADER)
    empty = mod.layer_row({**row, "stored": 0, "states": 0, "sets": 0, "most": 0, "no_miss": 0})
    assert empty.split()[5:8] == ["0.00", "0", "0.0%"]


def test_the_plot_is_written(tmp_path: Path) -> None:
    mod = script()
    c = {"name": "n", "layers": [{"k": 1, "stored": 3}, {"k": 2, "stored": 0}]}
    out = tmp_path / "layers.png"
    mod.plot([c], out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--sizes", "ten"], "--sizes: not a comma-separated list of integers"),
        (["--time-limit", "0"], "--time-limit: must be > 0 s"),
        (["--sizes", "11"], "--sizes: no instances in"),
        (["--only", "nothing"], "--only: no instance of those sizes has such a name"),
    ],
)
def test_bad_arguments_stop_with_one_line(args: list[str], message: str) -> None:
    mod = script()
    assert_stops_with_one_line(lambda: mod.main(args), message)


def test_flight_timing_is_refused_with_one_line() -> None:
    mod = script()
    problem = paper("n06/L_A1", timing="flight", flight={"firmware": "px4"})
    assert problem.timing == "flight"
    with pytest.raises(SystemExit) as stop:
        mod.census(problem, 5.0)
    assert str(stop.value) == "n06/L_A1: the bounded kernel plans cruise timing only"
