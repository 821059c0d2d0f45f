"""Problem loading and validation: every bad input gets one clear line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import uavplan
from uavplan import geo
from uavplan.problem import ProblemError, problem_from_dict

BASE: dict[str, Any] = {
    "name": "p",
    "depot": {"lat": 52.2, "lon": 0.12},
    "waypoints": [
        {"id": "a", "lat": 52.21, "lon": 0.12, "payload_kg": 0.1, "deadline_s": 300, "app": "x"},
        {"id": "b", "lat": 52.2, "lon": 0.13, "payload_kg": -0.05, "deadline_s": 400, "app": "y"},
    ],
    "drone": "quad-1kg",
}


def with_change(path: str, value: Any) -> dict[str, Any]:
    doc = json.loads(json.dumps(BASE))
    node: Any = doc
    keys = path.split(".")
    for k in keys[:-1]:
        node = node[int(k)] if k.isdigit() else node[k]
    last = keys[-1]
    if value is KeyError:
        del node[last]
    elif last.isdigit():
        node[int(last)] = value
    else:
        node[last] = value
    return doc


def test_wgs84_positions_are_projected_about_the_depot() -> None:
    p = problem_from_dict(BASE)
    assert p.frame == "wgs84"
    # 0.01 degree of latitude is about 1113 m
    assert p.distances_m[0, 1] == pytest.approx(1113.0, rel=2e-3)
    x, y = geo.to_local(52.2, 0.13, 52.2, 0.12)
    assert p.waypoints[1].x_m == pytest.approx(x) and y == pytest.approx(0.0)
    lat, lon = geo.to_wgs84(x, y, 52.2, 0.12)
    assert (lat, lon) == pytest.approx((52.2, 0.13), abs=1e-12)


def test_problem_is_immutable() -> None:
    p = problem_from_dict(BASE)
    with pytest.raises(ValueError):
        p.distances_m[0, 1] = 5.0
    with pytest.raises(AttributeError):
        p.name = "other"  # type: ignore[misc]
    q = p.replace(name="other")
    assert q.name == "other" and p.name == "p"


def test_drone_overrides() -> None:
    doc = with_change(
        "drone",
        {
            "profile": "quad-1kg",
            "battery_mah": 2000,
            "nominal_voltage_v": 14.8,
            "reserve_wh": 5.0,
            "initial_charge": 0.9,
            "v_max": 10.0,
            "speed_step_ms": 1.0,
        },
    )
    d = problem_from_dict(doc).drone
    assert d.battery_wh == pytest.approx(29.6)
    assert d.energy_budget_wh == pytest.approx(29.6 * 0.9 - 5.0)
    assert list(d.speed_levels_ms) == [3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]


BAD = [
    ("waypoints", [], "waypoints: the list is empty"),
    ("waypoints.0.lat", 95.0, "waypoints[0].lat: must be within [-90, 90]"),
    ("depot.lon", 200.0, "depot.lon: must be within [-180, 180]"),
    ("waypoints.1.id", "a", "waypoints[1].id: duplicate id 'a'"),
    ("waypoints.0.deadline_s", -5, "waypoints[0].deadline_s: must be >= 0"),
    ("waypoints.0.deadline_s", KeyError, "waypoints[0].deadline_s: missing"),
    ("waypoints.0.payload_kg", "heavy", "waypoints[0].payload_kg: must be a number"),
    ("waypoints.0.colour", "red", "waypoints[0].colour: unknown field"),
    ("waypoints.0.service_s", -1, "waypoints[0].service_s: must be >= 0"),
    ("waypoints.0.app", "", "waypoints[0].app: must be a non-empty string"),
    ("extra", 1, "problem.extra: unknown field"),
    ("drone", "nope", "drone.profile: unknown profile 'nope'"),
    ("drone", {"profile": "quad-1kg", "v_min_ms": 9.0}, "drone.v_min_ms: 9 m/s exceeds v_max_ms"),
    (
        "drone",
        {"profile": "quad-1kg", "v_max_ms": 40.0},
        "drone.v_max_ms: 40 m/s is above what profile",
    ),
    ("drone", {"profile": "quad-1kg", "wings": 2}, "drone.wings: unknown field"),
    ("drone", {"profile": "quad-1kg", "initial_charge": 0.1}, "drone.initial_charge"),
    ("drone", {"profile": "quad-1kg", "empty_mass_kg": 0.0}, "drone.empty_mass_kg: must be > 0"),
    ("waypoints.0.payload_kg", 1.5, "exceeds the maximum take-off mass"),
    ("depot", {"x_m": 0, "y_m": 0}, "waypoints[0]: position in wgs84 but the depot is in local"),
    (
        "waypoints.0",
        {
            "id": "a",
            "lat": 52.2,
            "lon": 0.1,
            "x_m": 1,
            "payload_kg": 0.1,
            "deadline_s": 1,
            "app": "x",
        },
        "waypoints[0]: give lat/lon or x_m/y_m, not both",
    ),
    ("drone", KeyError, "drone: missing"),
]


@pytest.mark.parametrize(("path", "value", "message"), BAD, ids=[b[2][:40] for b in BAD])
def test_bad_input_names_the_field(path: str, value: Any, message: str) -> None:
    with pytest.raises(ProblemError) as info:
        problem_from_dict(with_change(path, value))
    text = str(info.value)
    assert message in text
    assert "\n" not in text


def test_nan_and_missing_file_and_bad_json(tmp_path: Path) -> None:
    f = tmp_path / "p.json"
    f.write_text(json.dumps(BASE).replace('"deadline_s": 300', '"deadline_s": NaN'))
    with pytest.raises(ProblemError, match="NaN"):
        uavplan.load_problem(f)
    f.write_text("{ not json")
    with pytest.raises(ProblemError, match="not valid JSON"):
        uavplan.load_problem(f)
    with pytest.raises(ProblemError, match="file does not exist"):
        uavplan.load_problem(tmp_path / "missing.json")
    f.write_text(json.dumps(BASE))
    assert uavplan.load_problem(f).name == "p"


def test_speed_levels_include_v_max_off_the_step() -> None:
    doc = with_change("drone", {"profile": "quad-1kg", "v_min_ms": 3.0, "v_max_ms": 7.8})
    levels = problem_from_dict(doc).drone.speed_levels_ms
    assert levels[-1] == 7.8 and levels[-2] == 7.5
    assert np.all(np.diff(levels) > 0)
