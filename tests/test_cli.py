"""The command line: the README's commands, JSON output, and clear errors for bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import EXAMPLES, run_cli
from uavplan.cli import main


def test_plan_default_example_prints_legs_totals_and_apps() -> None:
    res = run_cli("plan")
    assert res.code == 0
    out = res.out
    assert "campus-deliveries" in out and "proven optimal" in out
    for word in ("from", "speed m/s", "dist m", "arrive", "deadline", "mass kg", "energy Wh"):
        assert word in out
    assert "met 6/8" in out and "missed 2" in out
    assert "per application" in out and "pharmacy" in out


def test_plan_json() -> None:
    res = run_cli("plan", EXAMPLES / "five_stops_local.json", "--json", "--method", "exact")
    assert res.code == 0
    doc = res.json()
    assert doc["method"] == "exact" and doc["optimal"] is True and doc["feasible"] is True
    assert doc["met"] + doc["missed"] == 5
    assert doc["legs"][0]["from"] == "depot"
    assert sum(leg["energy_wh"] + leg["hover_energy_wh"] for leg in doc["legs"]) == pytest.approx(
        doc["energy_wh"]
    )
    assert doc["stats"]["wall_ms"] > 0


def test_output_file_and_methods(tmp_path: Path) -> None:
    out = tmp_path / "plan.json"
    for method in ("greedy", "anneal", "brute", "exact", "auto"):
        f = EXAMPLES / "five_stops_local.json"
        res = run_cli("plan", f, "--method", method, "-o", out, "--seed", "2", "--time-limit", "5")
        assert res.code == 0
        assert json.loads(out.read_text())["method"].endswith(method) or method == "auto"


def test_evaluate_command() -> None:
    f = EXAMPLES / "five_stops_local.json"
    res = run_cli("evaluate", f, "--order", "C,A,B,E,D", "--speeds", "10", "--json")
    assert res.code == 0
    doc = res.json()
    assert doc["order"] == ["C", "A", "B", "E", "D"] and doc["feasible"]
    res = run_cli("evaluate", f, "--order", "A,Q", "--speeds", "8")
    assert res.code == 2
    assert "unknown waypoint id 'Q'" in res.err


BAD_DOCS = {
    "malformed": ("{", "not valid JSON"),
    "unknown-field": (
        '{"depot": {"x_m": 0, "y_m": 0}, "waypoints": [], "drone": "quad-1kg", "x": 1}',
        "problem.x: unknown field",
    ),
    "empty": (
        '{"depot": {"x_m": 0, "y_m": 0}, "waypoints": [], "drone": "quad-1kg"}',
        "waypoints: the list is empty",
    ),
    "nan": ('{"depot": {"x_m": NaN, "y_m": 0}, "waypoints": [], "drone": "quad-1kg"}', "NaN"),
    "profile": (
        '{"depot": {"x_m": 0, "y_m": 0}, "waypoints": [{"id": "a", "x_m": 1, "y_m": 1,'
        ' "payload_kg": 0,'
        ' "deadline_s": 1, "app": "x"}], "drone": "hexa-9"}',
        "unknown profile 'hexa-9'",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_DOCS))
def test_bad_input_exit_2_one_line(case: str, tmp_path: Path) -> None:
    text, message = BAD_DOCS[case]
    f = tmp_path / "p.json"
    f.write_text(text)
    out = tmp_path / "out.json"
    res = run_cli("plan", f, "-o", out)
    assert res.code == 2
    err = res.error_line
    assert message in err and err.startswith("error: ")
    assert "Traceback" not in res.err
    assert not out.exists()  # nothing half-written


def test_bad_options_exit_2() -> None:
    res = run_cli("plan", "--method", "fastest")
    assert res.code == 2
    assert "--method: unknown 'fastest'" in res.err
    assert run_cli("plan", "--time-limit", "0").code == 2
    res = run_cli("plan", "missing.json")
    assert res.code == 2
    assert "missing.json: file does not exist" in res.err


@pytest.mark.parametrize("module", ["uavplan", "uavplan.cli"])
def test_console_script_runs_as_a_process(module: str) -> None:
    res = subprocess.run(
        [sys.executable, "-m", module, "plan", "--json", "--time-limit", "5"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["problem"] == "campus-deliveries"
    bad = subprocess.run(
        [sys.executable, "-m", module, "plan", "nowhere.json"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr


def test_nothing_reachable_says_so(tmp_path: Path) -> None:
    doc = {
        "depot": {"x_m": 0, "y_m": 0},
        "waypoints": [
            {"id": "far", "x_m": 20000, "y_m": 0, "payload_kg": 0.1, "deadline_s": 9000, "app": "a"}
        ],
        "drone": "quad-1kg",
    }
    f = tmp_path / "far.json"
    f.write_text(json.dumps(doc))
    res = run_cli("plan", f)
    assert res.code == 0
    out = res.out
    assert "nothing planned" in out and "met 0/1" in out


def test_cold_cache_detection(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from uavplan._jit import HAVE_NUMBA, cache_is_cold

    if not HAVE_NUMBA:
        assert cache_is_cold(main) is False
        return
    (tmp_path / "fresh_kernel.py").write_text(
        "import numba\n\n@numba.njit(cache=True)\ndef twice(x):\n    return 2.0 * x\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    import importlib

    mod = importlib.import_module("fresh_kernel")
    assert cache_is_cold(mod.twice) is True  # never compiled: no cache on disk
    assert mod.twice(2.0) == 4.0
    assert cache_is_cold(mod.twice) is False
