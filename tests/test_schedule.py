"""The schedule evaluator against a hand-computed flight, and its semantics."""

from __future__ import annotations

import math

import pytest

from tests.helpers import local_problem
from uavplan import evaluate, power

QUAD = power.load("quad-1kg")


def three_stop():
    return local_problem(
        [
            {
                "id": "A",
                "x_m": 300.0,
                "y_m": 400.0,
                "payload_kg": 0.2,
                "deadline_s": 70.0,
                "app": "x",
            },
            {
                "id": "B",
                "x_m": 300.0,
                "y_m": 0.0,
                "payload_kg": -0.1,
                "deadline_s": 100.0,
                "app": "y",
                "service_s": 10.0,
            },
            {
                "id": "C",
                "x_m": 0.0,
                "y_m": -600.0,
                "payload_kg": 0.3,
                "deadline_s": 500.0,
                "app": "x",
            },
        ]
    )


def test_hand_computed_flight() -> None:
    p = three_stop()
    plan = evaluate(p, ["A", "B"], [5.0, 8.0, 4.0])
    # take-off mass: 1.0 + 0.2 + 0.3 (C's parcel stays aboard: C is skipped)
    assert p.takeoff_mass_kg == pytest.approx(1.5)
    assert [leg.mass_kg for leg in plan.legs] == pytest.approx([1.5, 1.3, 1.4])
    # depot->A 500 m at 5 m/s = 100 s: late (deadline 70)
    # A->B 400 m at 8 m/s = 50 s: arrive 150 s, late (deadline 100); hover 10 s
    # B->depot 300 m at 4 m/s = 75 s: land at 235 s
    assert [leg.arrive_s for leg in plan.legs] == pytest.approx([100.0, 150.0, 235.0])
    assert [leg.depart_s for leg in plan.legs] == pytest.approx([0.0, 100.0, 160.0])
    e = (
        QUAD.power_w(1.5, 5.0) * 500 / 5.0
        + QUAD.power_w(1.3, 8.0) * 400 / 8.0
        + QUAD.hover_power_w(1.3) * 10.0
        + QUAD.power_w(1.4, 4.0) * 300 / 4.0
    ) / 3600.0
    assert plan.energy_wh == pytest.approx(e, rel=1e-12)
    assert plan.legs[1].hover_energy_wh == pytest.approx(QUAD.hover_power_w(1.3) * 10 / 3600)
    assert plan.duration_s == pytest.approx(235.0)
    assert plan.met == 0 and plan.missed == 3
    assert plan.skipped == ("C",)
    assert plan.apps == {"x": {"met": 0, "missed": 2}, "y": {"met": 0, "missed": 1}}
    assert plan.feasible and plan.violations == ()
    assert plan.remaining_wh == pytest.approx(p.drone.battery_wh - e)
    assert plan.objective == (3, 1, plan.energy_wh)


def test_met_at_exactly_the_deadline() -> None:
    p = local_problem(
        [{"id": "A", "x_m": 400.0, "y_m": 0.0, "payload_kg": 0.1, "deadline_s": 50.0, "app": "x"}]
    )
    assert evaluate(p, ["A"], [8.0, 8.0]).met == 1  # 400 / 8 = 50.0 exactly
    assert evaluate(p, ["A"], [7.5, 8.0]).met == 0


def test_skipped_pickup_is_never_carried() -> None:
    p = three_stop()
    plan = evaluate(p, ["C"], [8.0, 8.0])
    # A's parcel stays aboard, B's pickup never happens
    assert [leg.mass_kg for leg in plan.legs] == pytest.approx([1.5, 1.2])


def test_infeasible_energy_and_speed_are_reported() -> None:
    p = local_problem(
        [
            {
                "id": "A",
                "x_m": 9000.0,
                "y_m": 0.0,
                "payload_kg": 0.1,
                "deadline_s": 5000.0,
                "app": "x",
            }
        ],
        initial_charge=0.3,
    )
    plan = evaluate(p, ["A"], [8.0, 8.0])
    assert not plan.feasible
    assert any("exceeds the budget" in v for v in plan.violations)
    fast = evaluate(three_stop(), ["A"], [9.0, 8.0])
    assert not fast.feasible and "outside [3, 8]" in fast.violations[0]


def test_bad_orders_are_rejected() -> None:
    p = three_stop()
    with pytest.raises(ValueError, match="twice"):
        evaluate(p, ["A", "A"], [5.0, 5.0, 5.0])
    with pytest.raises(ValueError, match="unknown waypoint"):
        evaluate(p, ["Z"], [5.0, 5.0])
    with pytest.raises(ValueError, match="need 2 speeds"):
        evaluate(p, ["A"], [5.0])


def test_plan_json_has_the_documented_fields() -> None:
    doc = evaluate(three_stop(), ["B", "A", "C"], [8.0, 8.0, 8.0, 8.0]).to_dict()
    for key in (
        "problem",
        "method",
        "optimal",
        "met",
        "missed",
        "skipped",
        "feasible",
        "energy_wh",
        "energy_budget_wh",
        "duration_s",
        "legs",
        "stops",
        "apps",
        "stats",
        "drone",
    ):
        assert key in doc
    assert doc["legs"][0]["from"] == "depot" and doc["legs"][-1]["to"] == "depot"
    for key in (
        "from",
        "to",
        "distance_m",
        "speed_ms",
        "depart_s",
        "arrive_s",
        "mass_kg",
        "energy_wh",
    ):
        assert key in doc["legs"][0]
    for key in ("id", "app", "arrive_s", "deadline_s", "met"):
        assert key in doc["stops"][0]
    for key in ("profile", "empty_mass_kg", "max_takeoff_mass_kg", "energy_budget_wh", "speeds_ms"):
        assert key in doc["drone"]
    assert doc["drone"]["speeds_ms"] == [3.0 + 0.5 * k for k in range(11)]
    assert math.isclose(doc["legs"][0]["distance_m"], 300.0)
