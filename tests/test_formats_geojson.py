"""GeoJSON export: depot, stops and legs as a FeatureCollection, against golden files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import uavplan
from tests.helpers import DATA, EXAMPLES, rounded, run_cli
from uavplan.formats.geojson import to_geojson
from uavplan.problem import Problem


def test_geojson_features(campus: Problem) -> None:
    plan = uavplan.solve(campus, "exact")
    doc = to_geojson(plan)
    assert doc["type"] == "FeatureCollection"
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("depot") == 1
    assert kinds.count("stop") == len(plan.stops)
    assert kinds.count("skipped") == len(plan.skipped)
    assert kinds.count("leg") == len(plan.legs)
    depot = doc["features"][0]["geometry"]["coordinates"]
    assert depot == [campus.depot.lon, campus.depot.lat]
    stops = [f for f in doc["features"] if f["properties"]["kind"] == "stop"]
    for f, s in zip(stops, plan.stops, strict=True):
        p = f["properties"]
        assert {"id", "app", "deadline", "arrival", "met", "payload"} <= set(p)
        assert (p["id"], p["arrival"], p["met"], p["payload"]) == (
            s.id,
            s.arrive_s,
            s.met,
            s.payload_kg,
        )
    legs = [f for f in doc["features"] if f["properties"]["kind"] == "leg"]
    for f, leg in zip(legs, plan.legs, strict=True):
        p = f["properties"]
        assert (p["speed"], p["mass"], p["energy"]) == (leg.speed_ms, leg.mass_kg, leg.energy_wh)
        assert f["geometry"]["type"] == "LineString"
    assert legs[0]["geometry"]["coordinates"][0] == depot
    assert legs[-1]["geometry"]["coordinates"][-1] == depot


@pytest.mark.parametrize(
    ("example", "extra"),
    [("campus_deliveries", []), ("five_stops_local", ["--origin", "52.2,0.12"])],
)
def test_geojson_golden(example: str, extra: list[str], tmp_path: Path) -> None:
    problem = EXAMPLES / f"{example}.json"
    plan_json = DATA / "golden" / f"{example}.plan.json"
    out = tmp_path / "out.geojson"
    res = run_cli(
        "export", str(plan_json), "--problem", str(problem), "-f", "geojson", "-o", str(out), *extra
    )
    assert res.code == 0
    expected = json.loads((DATA / "golden" / f"{example}.geojson").read_text())
    assert rounded(json.loads(out.read_text()), drop=("method",)) == rounded(
        expected, drop=("method",)
    )
