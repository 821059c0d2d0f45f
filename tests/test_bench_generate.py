"""The benchmark generator: the committed suites regenerate byte-identically."""

from __future__ import annotations

import filecmp
import json
import math
from pathlib import Path

import pytest

from tests.helpers import run_cli
from uavplan.bench import generate
from uavplan.cli import main
from uavplan.problem import problem_from_dict

ROOT = Path(__file__).parent.parent
SUITES = ROOT / "benchmarks"


@pytest.mark.parametrize("suite", ["paper", "scaling"])
def test_committed_suite_regenerates_byte_identically(suite: str, tmp_path: Path) -> None:
    paths = generate.write_suite(suite, tmp_path)
    assert len(paths) == (108 if suite == "paper" else 54)
    for p in [*paths, tmp_path / "suite.json"]:
        committed = SUITES / suite / p.relative_to(tmp_path)
        assert committed.is_file(), committed
        assert filecmp.cmp(p, committed, shallow=False), committed


def test_same_seed_same_bytes_other_seed_differs(tmp_path: Path) -> None:
    spec = generate.Spec("paper", 7, "M", "C", 3)
    assert generate.dumps(generate.instance(spec, 5)) == generate.dumps(generate.instance(spec, 5))
    assert generate.instance(spec, 5) != generate.instance(spec, 6)


def test_paper_suite_shape() -> None:
    specs = list(generate.specs("paper"))
    assert len(specs) == 108
    names = {s.name for s in specs}
    assert "n07/M_C3" in names and "n10/H_A1" in names
    for s in specs:
        doc = generate.instance(s)
        p = problem_from_dict(doc)
        assert p.n == s.n
        assert p.takeoff_mass_kg < p.drone.max_takeoff_mass_kg
        lo, hi = generate.PAYLOAD_CLASSES[s.cls]
        assert all(lo <= w.payload_kg <= hi for w in p.waypoints)
        assert 2 <= len(p.apps) <= 4
        assert all(w.x_m**2 + w.y_m**2 <= (generate.RADIUS_M + 1) ** 2 for w in p.waypoints)
        # every deadline is reachable flying straight there at the top speed
        assert all(
            w.deadline_s >= (w.x_m**2 + w.y_m**2) ** 0.5 / generate.V_MAX_MS - 0.1
            for w in p.waypoints
        )


def test_scaling_variants() -> None:
    for s in generate.specs("scaling"):
        p = problem_from_dict(generate.instance(s))
        heaviest = p.takeoff_mass_kg + sum(-w.payload_kg for w in p.waypoints if w.payload_kg < 0)
        assert heaviest < p.drone.max_takeoff_mass_kg
        if s.variant == "pickup":
            assert any(w.payload_kg < 0 for w in p.waypoints)
        if s.variant == "service":
            assert all(w.service_s > 0 for w in p.waypoints)


def test_cli_generate_and_check(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "paper"
    assert main(["bench", "generate", "--suite", "paper", "--out", str(out)]) == 0
    assert main(["bench", "generate", "--suite", "paper", "--out", str(out), "--check"]) == 0
    victim = out / "n05" / "L_A1.json"
    doc = json.loads(victim.read_text())
    doc["waypoints"][0]["deadline_s"] += 1
    victim.write_text(json.dumps(doc))
    capsys.readouterr()
    res = run_cli("bench", "generate", "--suite", "paper", "--out", str(out), "--check")
    assert res.code == 2
    err = res.err
    assert err.startswith("error: --check:") and err.count("\n") == 1
    assert main(["bench", "generate", "--suite", "nope"]) == 2


def test_random_instances_are_seeded_valid_and_inside_their_disc() -> None:
    doc = generate.random_instance(12, 1000)
    assert doc == generate.random_instance(12, 1000)
    assert doc != generate.random_instance(12, 1001)
    problem = problem_from_dict(doc)
    assert problem.n == 12
    lo, hi = generate.RANDOM_PAYLOAD_KG
    for w in doc["waypoints"]:
        assert math.hypot(w["x_m"], w["y_m"]) <= generate.RANDOM_RADIUS_M
        assert lo <= w["payload_kg"] <= hi
        assert 0.2 * 12 * generate.RANDOM_RADIUS_M / 5.0 <= w["deadline_s"]
        assert w["deadline_s"] <= 12 * generate.RANDOM_RADIUS_M / 5.0
