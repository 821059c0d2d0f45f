"""``uavplan import-plan``: a QGroundControl .plan (the real sample QGroundControl wrote) and a
requests sidecar become a problem; clear one-line errors for what cannot be read."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

import uavplan
from tests.helpers import DATA, run_cli
from uavplan.cli import main
from uavplan.formats import FormatError, qgc
from uavplan.formats.mission import MissionOptions

SAMPLE = DATA / "qgroundcontrol_sample.plan"
REQUESTS = DATA / "qgroundcontrol_sample_requests.csv"


def test_import_the_qgroundcontrol_sample(tmp_path: Path) -> None:
    out = tmp_path / "problem.json"
    res = run_cli("import-plan", str(SAMPLE), "--requests", str(REQUESTS), "-o", str(out))
    assert res.code == 0
    err = res.err
    # what it ignored: take-off, the camera command, return to launch
    assert "item 1: NAV_TAKEOFF (22)" in err
    assert "item 3: IMAGE_START_CAPTURE (2000)" in err
    assert "item 6: NAV_RETURN_TO_LAUNCH (20)" in err
    assert err.count("ignored") == 3
    doc = json.loads(out.read_text())
    assert doc["depot"] == {"lat": 47.3977507, "lon": 8.5456075}
    assert [w["id"] for w in doc["waypoints"]] == ["east-lawn", "north-lab", "wp5"]
    assert [(w["lat"], w["lon"]) for w in doc["waypoints"]] == [
        (47.39777106, 8.5466122),
        (47.39827377, 8.54660532),
        (47.39827842, 8.54560824),
    ]
    assert doc["waypoints"][0]["service_s"] == 5.0
    assert doc["waypoints"][2]["payload_kg"] == -0.05
    problem = uavplan.load_problem(out)
    assert problem.frame == "wgs84" and problem.n == 3
    plan = uavplan.solve(problem, "exact")
    assert plan.feasible


def test_import_then_export_keeps_the_positions(tmp_path: Path) -> None:
    out = tmp_path / "problem.json"
    assert main(["import-plan", str(SAMPLE), "--requests", str(REQUESTS), "-o", str(out)]) == 0
    problem = uavplan.load_problem(out)
    plan = uavplan.solve(problem, "exact")
    again = qgc.read_plan(qgc.to_plan_dict(plan, MissionOptions(release="none")))
    sample = qgc.load_plan_file(SAMPLE)
    assert again.home[:2] == sample.home[:2]
    placed = {(round(w.lat, 7), round(w.lon, 7)) for w in sample.waypoints}
    assert {(w.lat, w.lon) for w in again.waypoints} == placed


def test_sidecar_json_keyed_by_id(tmp_path: Path) -> None:
    side = tmp_path / "req.json"
    side.write_text(
        json.dumps(
            {
                "wp2": {"payload_kg": 0.1, "deadline_s": 100, "app": "a"},
                "4": {"id": "four", "payload_kg": 0.1, "deadline_s": 100, "app": "b"},
                "wp5": {"payload_kg": 0.0, "deadline_s": 300, "app": "a"},
            }
        )
    )
    res = run_cli(
        "import-plan", str(SAMPLE), "--requests", str(side), "--name", "x", "--drone", "quad-1kg"
    )
    assert res.code == 0
    doc = json.loads(res.out)
    assert doc["name"] == "x"
    assert [w["id"] for w in doc["waypoints"]] == ["wp2", "four", "wp5"]


def _sample() -> dict[str, Any]:
    doc: dict[str, Any] = json.loads(SAMPLE.read_text())
    return doc


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.update(fileType="GeoFence"), "not a QGroundControl plan"),
        (lambda d: d["mission"].pop("plannedHomePosition"), "plannedHomePosition"),
        (
            lambda d: d["mission"]["items"][1].update(frame=1),
            "items[1].frame: NAV_WAYPOINT in frame 1",
        ),
        (lambda d: d["mission"]["items"][1]["params"].__setitem__(4, None), "latitude is None"),
        (lambda d: d["mission"].update(items=[]), "no NAV_WAYPOINT"),
    ],
)
def test_bad_plans(mutate: Any, message: str, tmp_path: Path) -> None:
    doc = _sample()
    mutate(doc)
    bad = tmp_path / "bad.plan"
    bad.write_text(json.dumps(doc))
    out = tmp_path / "problem.json"
    res = run_cli("import-plan", str(bad), "--requests", str(REQUESTS), "-o", str(out))
    assert res.code == 2
    err = res.err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_not_json_and_missing_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.plan"
    bad.write_text("QGC WPL 110\n")
    res = run_cli("import-plan", str(bad), "--requests", str(REQUESTS))
    assert res.code == 2
    assert "not a QGroundControl plan" in res.err
    res = run_cli("import-plan", str(tmp_path / "none.plan"), "--requests", str(REQUESTS))
    assert res.code == 2
    assert "cannot be read" in res.err


@pytest.mark.parametrize(
    ("csv", "message"),
    [
        ("seq,payload_kg,deadline_s,app\n2,0.1,100,a\n", "no row for NAV_WAYPOINT seq 4, 5"),
        (
            "seq,payload_kg,deadline_s,app\n2,0.1,100,a\n3,0.1,1,a\n4,0,1,a\n5,0,1,a\n",
            "seq: 3 is not a NAV_WAYPOINT",
        ),
        (
            "seq,payload_kg,deadline_s,app\n2,0.1,100,a\n2,0.1,1,a\n4,0,1,a\n5,0,1,a\n",
            "a second row for waypoint seq 2",
        ),
        (
            "seq,payload_kg,deadline_s,app\n2,heavy,100,a\n4,0,1,a\n5,0,1,a\n",
            "payload_kg: not a number",
        ),
        ("seq,payload_kg,deadline_s\n2,0.1,100\n4,0,1\n5,0,1\n", "app: missing"),
        ("seq,weight\n2,1\n", "unknown column 'weight'"),
        ("id,payload_kg,deadline_s,app\nnowhere,0.1,1,a\n", "'nowhere' names no waypoint"),
        (
            "seq,payload_kg,deadline_s,app\n2,0.1,-5,a\n4,0,1,a\n5,0,1,a\n",
            "deadline_s: must be >= 0",
        ),
    ],
)
def test_bad_sidecars(csv: str, message: str, tmp_path: Path) -> None:
    side = tmp_path / "req.csv"
    side.write_text(csv)
    out = tmp_path / "problem.json"
    res = run_cli("import-plan", str(SAMPLE), "--requests", str(side), "-o", str(out))
    assert res.code == 2
    err = res.err
    assert message in err, err
    assert err.count("error:") == 1 and "Traceback" not in err
    assert not out.exists()


def test_read_plan_rejects_non_objects() -> None:
    with pytest.raises(FormatError, match="not a QGroundControl plan"):
        qgc.read_plan([1, 2, 3])


def test_sidecar_bay_column(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A bay column puts each parcel in its payload bay (listed by --bays); the exported
    mission then opens that bay's servo at that stop."""
    rows = REQUESTS.read_text().splitlines()
    table = tmp_path / "requests.csv"
    table.write_text(
        "\n".join([rows[0] + ",bay", rows[1] + ",front", rows[2] + ",rear", rows[3] + ","]) + "\n"
    )
    bays = tmp_path / "bays.json"
    bays.write_text(
        json.dumps(
            [{"id": "front", "servo": 9, "pwm": 1900}, {"id": "rear", "servo": 10, "pwm": 1100}]
        )
    )
    out = tmp_path / "p.json"
    base = ["import-plan", str(SAMPLE), "--requests", str(table)]
    assert main([*base, "--bays", str(bays), "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert [w.get("bay") for w in doc["waypoints"]] == ["front", "rear", None]
    assert [b["id"] for b in doc["payload_bays"]] == ["front", "rear"]
    problem = uavplan.load_problem(out)
    plan = uavplan.evaluate(problem, ["east-lawn", "north-lab"], [8.0, 8.0, 8.0])
    items = qgc.to_plan_dict(plan, MissionOptions(release="none"))["mission"]["items"]
    servos = [(it["params"][0], it["params"][1]) for it in items if it["command"] == 183]
    assert servos == [(9, 1900), (10, 1100)]
    capsys.readouterr()
    assert main([*base, "-o", str(tmp_path / "q.json")]) == 2  # bays named, none listed
    err = capsys.readouterr().err.strip()
    assert "bay" in err and "--bays" in err and "\n" not in err
    bays.write_text(json.dumps([{"id": "front", "servo": 9, "pwm": 1900}]))
    assert main([*base, "--bays", str(bays), "-o", str(tmp_path / "q.json")]) == 2
    assert "rear" in capsys.readouterr().err
    assert not (tmp_path / "q.json").exists()
