"""The benchmark runner: results table, re-check by the evaluator, baselines, report."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from tests.helpers import run_cli
from uavplan.bench import BenchError
from uavplan.bench.report import headline, write_report
from uavplan.bench.run import (
    COLUMNS,
    RunConfig,
    check_rows,
    instance_files,
    load_problems,
    run,
    run_instance,
    write_results,
)
from uavplan.cli import main
from uavplan.errors import MissingDependencyError
from uavplan.problem import load_problem
from uavplan.schedule import evaluate

ROOT = Path(__file__).parent.parent
PAPER = ROOT / "benchmarks" / "paper"
FAST = RunConfig(time_limit_s=0.3, repeats=1, iterations=500)


def tiny_suite(tmp_path: Path, names: list[str]) -> Path:
    """A suite folder holding copies of a few paper instances (with a manifest)."""
    folder = tmp_path / "suite"
    for name in names:
        dst = folder / f"{name}.json"
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_bytes((PAPER / f"{name}.json").read_bytes())
    (folder / "suite.json").write_text(json.dumps({"suite": "tiny", "instances": names}))
    return folder


NAMES = ["n05/L_A1", "n08/M_C2", "n10/H_A3"]


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, object]]:
    tmp = tmp_path_factory.mktemp("run")
    folder = tiny_suite(tmp, NAMES)
    doc = run(
        instance_files(folder),
        ["greedy", "anneal", "exact"],
        FAST,
        workers=2,
        progress=False,
        suite=str(folder),
    )
    out = tmp / "out"
    write_results(doc, out)
    return out, doc


def test_results_table(results: tuple[Path, dict[str, object]]) -> None:
    out, doc = results
    rows = doc["results"]
    assert isinstance(rows, list)
    assert [(r["instance"], r["method"]) for r in rows] == [
        (n, m) for n in NAMES for m in ("greedy", "anneal", "exact")
    ]
    with (out / "results.csv").open() as f:
        table = list(csv.DictReader(f))
    assert tuple(table[0]) == COLUMNS
    assert len(table) == 9
    for r in rows:
        assert r["feasible"] is True
        assert r["met"] + r["missed"] == r["n"]
        if r["method"] == "exact":
            assert r["optimal"] is True
    # exact is the optimum: nobody misses fewer
    for name in NAMES:
        sel = {r["method"]: r for r in rows if r["instance"] == name}
        assert sel["exact"]["missed"] <= min(r["missed"] for r in sel.values())
    meta = json.loads((out / "results.json").read_text())["meta"]
    assert meta["instances"] == 3 and meta["engine"] == "process"


def test_recheck_catches_inconsistent_results(results: tuple[Path, dict[str, object]]) -> None:
    _, doc = results
    problems = load_problems(doc)
    rows = [dict(r) for r in doc["results"]]  # type: ignore[attr-defined]
    check_rows(rows, problems)  # the real rows pass
    for field, value in (("met", +1), ("energy_wh", -0.5), ("skipped", +1)):
        bad = [dict(r) for r in rows]
        bad[4][field] += value
        with pytest.raises(BenchError, match=f"{field} is"):
            check_rows(bad, problems)
    # an energy-infeasible plan: fly everything at the slowest speed, claim it is fine
    bad = [dict(r) for r in rows]
    target = bad[-1]
    p = problems[target["instance"]]
    order = [w.id for w in p.waypoints]
    slow = evaluate(p, order, [3.0] * (p.n + 1))
    assert not slow.feasible
    target.update(
        order=order,
        speeds_ms=[3.0] * (p.n + 1),
        met=slow.met,
        missed=slow.missed,
        skipped=0,
        energy_wh=slow.energy_wh,
    )
    with pytest.raises(BenchError, match="infeasible"):
        check_rows(bad, problems)
    # a plan claimed optimal that another method beats exposes the claim
    bad = [dict(r) for r in rows]
    by = {(r["instance"], r["method"]): r for r in bad}
    worse = [
        by[(name, "greedy")]
        for name in NAMES
        if (by[(name, "greedy")]["missed"], by[(name, "greedy")]["skipped"])
        > (by[(name, "exact")]["missed"], by[(name, "exact")]["skipped"])
    ]
    assert worse, "greedy matched the optimum everywhere: pick other instances"
    worse[0]["optimal"] = True
    with pytest.raises(BenchError, match="claimed optimal"):
        check_rows(bad, problems)


def test_cli_check_and_report(
    results: tuple[Path, dict[str, object]], capsys: pytest.CaptureFixture[str]
) -> None:
    out, doc = results
    assert main(["bench", "check", str(out)]) == 0
    report = write_report(out, out)
    text = report.read_text()
    assert "Deadlines met per n" in text and "paper's method" not in text.split("##")[0]
    assert (out / "met_deadlines.png").stat().st_size > 1000
    assert (out / "latency.png").stat().st_size > 1000
    h = headline(doc["results"])  # type: ignore[arg-type]
    assert h["anneal_optimal"][1] == 3
    assert set(h["met_pct"]["exact"]) == {5, 8, 10}
    # a tampered results file fails the check loudly, in one line
    bad = json.loads((out / "results.json").read_text())
    bad["results"][0]["missed"] += 1
    tampered = out.parent / "tampered"
    tampered.mkdir()
    (tampered / "results.json").write_text(json.dumps(bad))
    capsys.readouterr()
    res = run_cli("bench", "check", str(tampered))
    assert res.code == 2
    err = res.err
    assert "re-check failed" in err and err.count("\n") == 1


def test_cli_run_small(tmp_path: Path) -> None:
    folder = tiny_suite(tmp_path, ["n05/M_A2"])
    out = tmp_path / "res"
    code = main(
        [
            "bench",
            "run",
            "--suite",
            str(folder),
            "--methods",
            "greedy,exact",
            "--workers",
            "1",
            "--repeats",
            "2",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0
    doc = json.loads((out / "results.json").read_text())
    assert [r["method"] for r in doc["results"]] == ["greedy", "exact"]
    assert all(r["runs"] == 2 for r in doc["results"])
    assert (
        main(["bench", "run", "--suite", str(folder), "--methods", "nope", "--out", str(out)]) == 2
    )
    assert main(["bench", "run", "--suite", str(tmp_path / "missing")]) == 2


def test_profile_override(tmp_path: Path) -> None:
    text = (PAPER / "n06" / "L_C1.json").read_text()
    rows = run_instance(text, ["greedy"], RunConfig(repeats=1, profile="quad-1kg"))
    assert rows[0]["instance"] == "n06/L_C1" and rows[0]["class"] == "L"


def test_baselines_feasible_and_judged_by_our_evaluator() -> None:
    pytest.importorskip("ortools")
    pytest.importorskip("pyvrp")
    from uavplan.bench.baselines import ortools_tsp, pyvrp_pc

    for name in ("n06/M_A1", "n10/H_C1"):
        p = load_problem(PAPER / f"{name}.json")
        for mod in (ortools_tsp, pyvrp_pc):
            plan = mod.solve(p, time_limit_s=0.3, seed=0)
            again = evaluate(p, plan.order, plan.speeds_ms)
            assert plan.feasible and again.feasible
            assert (again.met, again.missed, again.skipped) == (plan.met, plan.missed, plan.skipped)
            assert again.energy_wh == pytest.approx(plan.energy_wh, abs=1e-9)
            assert plan.method == mod.name and plan.stats["truncated"] == 0
            assert plan.stats["speed_ms"] == 8.0
            # budgeting at the heaviest mass keeps the baseline's own plan safe, and our
            # speed optimizer never makes its order worse
            assert plan.stats["own_feasible"] is True
            assert plan.missed <= plan.stats["own_missed"]


def test_missing_extra_is_one_line(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import sys

    from uavplan.bench import require

    monkeypatch.setitem(sys.modules, "pyvrp", None)  # importing it now fails
    with pytest.raises(MissingDependencyError, match=r"pip install 'uavplan\[bench\]'"):
        require("pyvrp", "bench")
    folder = tiny_suite(tmp_path, ["n05/M_A2"])
    capsys.readouterr()
    code = main(
        [
            "bench",
            "run",
            "--suite",
            str(folder),
            "--methods",
            "greedy,pyvrp",
            "--out",
            str(tmp_path / "o"),
            "--no-progress",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert err == (
        "error: pyvrp is not installed; install it with: python3 -m pip install 'uavplan[bench]'\n"
    )


def test_profile_that_cannot_carry_an_instance_leaves_it_out(tmp_path: Path) -> None:
    from uavplan.bench.run import RunConfig, run

    files = sorted((Path(__file__).parent.parent / "benchmarks" / "paper" / "n05").glob("*.json"))
    heavy = [f for f in files if f.name.startswith(("H_", "L_"))][:4]
    doc = run(heavy, ["greedy"], RunConfig(profile="liu-2017-iris"), workers=1, progress=False)
    names = {r["instance"] for r in doc["results"]}
    excluded = {e["instance"] for e in doc["meta"]["excluded"]}
    assert names and excluded  # light ones fly, heavy ones exceed the IRIS+'s 1.682 kg
    assert names.isdisjoint(excluded) and len(names) + len(excluded) == len(heavy)
    assert all("maximum take-off mass" in e["reason"] for e in doc["meta"]["excluded"])


def test_run_in_both_timing_modes(tmp_path: Path) -> None:
    """A cruise run stores, per row, the deadlines it reports met that each autopilot's
    flight misses; a flight run plans with the flight model (exact proves its optimum under
    it); the re-check and the report follow the run's timing."""
    from uavplan.bench.flight_misses import FIRMWARES, tabulate

    folder = tiny_suite(tmp_path, ["n08/L_A2", "n10/H_C2"])
    files = instance_files(folder)
    cruise = run(files, ["greedy", "exact"], FAST, workers=1, progress=False, suite=str(folder))
    for row in cruise["results"]:
        assert set(row["flight_check"]) == set(FIRMWARES)
        for c in row["flight_check"].values():
            assert len(c["lost"]) <= c["met_cruise"] == row["met"]
    table = tabulate(cruise["results"], ("method",))
    assert {k[0] for k in table} == {"greedy", "exact"}
    assert sum(c[2] for c in table.values()) > 0  # l / V promises a deadline that is missed
    flight_cfg = RunConfig(
        time_limit_s=0.3, repeats=1, iterations=500, timing="flight", firmware="px4", min_hold_s=3
    )
    flown = run(
        files, ["greedy", "exact"], flight_cfg, workers=1, progress=False, suite=str(folder)
    )
    assert all(r["feasible"] for r in flown["results"])
    assert not any(r["optimal"] for r in flown["results"] if r["method"] == "greedy")
    assert all("flight_check" not in r for r in flown["results"])
    problems = load_problems(flown, str(folder))
    assert all(p.timing == "flight" and p.flight is not None for p in problems.values())
    assert all(p.flight.min_hold_s == 3 for p in problems.values() if p.flight is not None)
    check_rows(flown["results"], problems)
    with pytest.raises(BenchError):  # cruise problems do not confirm flight-timed figures
        check_rows(flown["results"], load_problems(cruise, str(folder)))
    pytest.importorskip("matplotlib")
    for name, doc in (("cruise", cruise), ("flight", flown)):
        out = tmp_path / name
        write_results(doc, out)
        text = write_report(out, out).read_text()
        assert ("## Cruise-timed plans flown" in text) == (name == "cruise")
        assert ("timing flight (px4, least hold 3 s)" in text) == (name == "flight")


def test_cli_run_timing_options(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tiny_suite(tmp_path, ["n08/L_A2"])
    base = ["bench", "run", "--suite", str(folder), "--methods", "greedy", "--workers", "1"]
    base += ["--repeats", "1", "--no-progress", "--out", str(tmp_path / "r")]
    assert main([*base, "--timing", "flight"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--firmware" in err and "\n" not in err
    assert main([*base, "--min-hold", "3"]) == 2
    assert "--min-hold" in capsys.readouterr().err
    assert main([*base, "--timing", "flight", "--firmware", "ardupilot"]) == 0
    doc = json.loads((tmp_path / "r" / "results.json").read_text())
    assert doc["meta"]["config"]["timing"] == "flight"
    assert doc["meta"]["config"]["firmware"] == "ardupilot"
    assert main(["bench", "check", str(tmp_path / "r"), "--suite", str(folder)]) == 0
