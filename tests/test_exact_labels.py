"""``benchmarks/exact_labels.py``: one row per instance with exact's labels and plan, saved
as JSON lines, and a second run compared with a first, plan for plan."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from types import ModuleType

import pytest

from tests.helpers import assert_stops_with_one_line, benchmark_script

ROOT = Path(__file__).resolve().parents[1]


def script() -> ModuleType:
    """The benchmark script, loaded as a module."""
    return benchmark_script("exact_labels")


def run(
    mod: ModuleType, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
    *args: str,
) -> str:  # fmt: skip
    """``main()`` with these command-line arguments; returns what it printed."""
    monkeypatch.setattr(sys, "argv", ["exact_labels.py", *args])
    mod.main()
    return str(capsys.readouterr().out)


def test_a_run_saves_its_rows_and_a_second_run_matches_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from uavplan.problem import problem_from_dict
    from uavplan.solvers import exact

    mod = script()
    saved = tmp_path / "before.jsonl"
    common = ("--suite", "paper", "--sizes", "8", "--only", "H_C1,M_A1")
    first = run(mod, monkeypatch, capsys, *common, "--save", str(saved))
    rows = [json.loads(line) for line in saved.read_text().splitlines()]
    assert [r["instance"] for r in rows] == ["n08/H_C1", "n08/M_A1"]
    for r in rows:  # each row is exact's own plan and figures
        problem = problem_from_dict(
            json.loads((ROOT / "benchmarks" / "paper" / f"{r['instance']}.json").read_text())
        )
        plan = exact.solve(problem)
        assert r["order"] == list(plan.order) and r["speeds_ms"] == list(plan.speeds_ms)
        assert (r["missed"], r["skipped"]) == (plan.missed, len(plan.skipped))
        assert r["labels_stored"] == plan.stats["labels_stored"] > 0
        assert r["status"] == "optimal" and r["instance"] in first
    second = run(mod, monkeypatch, capsys, *common, "--against", str(saved))
    assert second.count("same plan") == 2 and "x1.00 labels" in second
    assert "PLAN DIFFERS" not in second


def test_a_different_plan_is_reported() -> None:
    mod = script()
    row = {"order": ["a", "b"], "speeds_ms": [8.0, 8.0, 8.0], "missed": 1, "skipped": 0,
           "energy_wh": 3.0, "labels_stored": 50, "wall_s": 2.0}  # fmt: skip
    before = dict(row, labels_stored=100, wall_s=1.0)
    assert mod.compare(row, before) == "  x0.50 labels  x2.00 time  same plan"
    assert mod.compare(row, dict(before, order=["b", "a"])).endswith("PLAN DIFFERS")
    assert mod.compare(row, dict(before, energy_wh=3.0 + 1e-12)).endswith("PLAN DIFFERS")
    assert mod.compare(row, None) == ""


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--sizes", "x"), "--sizes: not a comma-separated list of integers"),
        (("--sizes", "7", "--suite", "scaling"), "--sizes: no instances in"),
        (("--suite", "paper", "--sizes", "8", "--only", "nope"), "--only: no instance"),
        (("--time-limit", "0"), "--time-limit: must be > 0"),
    ],
)
def test_bad_arguments_stop_with_one_line(
    args: tuple[str, ...], message: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    mod = script()
    monkeypatch.setattr(sys, "argv", ["exact_labels.py", *args])
    assert_stops_with_one_line(mod.main, message)
