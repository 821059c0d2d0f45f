"""Flight timing in the evaluator: the plan counts what the exported mission flies."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import uavplan
from tests.helpers import DATA, EXAMPLES
from tests.strategies import draw_order_and_speeds, problems
from uavplan.cli import main
from uavplan.flight.missions import nav_steps, read_mission
from uavplan.flight.predict import predict
from uavplan.flight.traces import SAME_PLACE_M
from uavplan.formats import FormatError
from uavplan.formats.mavlink_items import to_json
from uavplan.formats.mission import MissionOptions
from uavplan.formats.planfile import plan_from_dict
from uavplan.formats.wpl import to_wpl_text
from uavplan.problem import Problem, ProblemError, problem_from_dict
from uavplan.schedule import Plan

GOLDEN = json.loads((DATA / "golden" / "campus_deliveries.plan.json").read_text())


def campus_doc(**changes: Any) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads((EXAMPLES / "campus_deliveries.json").read_text())
    doc["drone"] = {"profile": "quad-1kg", "battery_wh": 80.0}
    doc.update(changes)
    return doc


def flown_by_the_model(plan: Plan, firmware: str, min_hold_s: float) -> list[float]:
    """Arrivals (s) the flight model predicts for the mission ``uavplan export`` writes,
    and the landing last."""
    spec = plan.problem.flight
    assert spec is not None
    opts = MissionOptions(
        firmware=firmware, min_hold_s=min_hold_s, release="none", origin=(52.2, 0.12)
    )
    with tempfile.TemporaryDirectory() as d:
        if firmware == "ardupilot":
            path = Path(d) / "m.waypoints"
            path.write_text(to_wpl_text(plan, opts))
        else:
            path = Path(d) / "m.json"
            path.write_text(json.dumps(to_json(plan, opts)))
        ev = predict(nav_steps(read_mission(path)), spec.params)
    arrivals = [e.arrive_s for e in ev.steps if e.kind == "waypoint"][:-1]  # not the depot
    return [*arrivals, ev.landed_s]


@pytest.mark.parametrize(("firmware", "hold"), [("ardupilot", 2.5), ("px4", 2.5), ("px4", 0.0)])
def test_evaluator_and_exported_mission_agree(firmware: str, hold: float) -> None:
    p = problem_from_dict(
        campus_doc(timing="flight", flight={"firmware": firmware, "min_hold_s": hold})
    )
    plan = uavplan.evaluate(p, GOLDEN["order"], GOLDEN["speeds_ms"])
    assert plan.feasible
    model = flown_by_the_model(plan, firmware, hold)
    ours = [s.arrive_s for s in plan.stops] + [plan.duration_s]
    assert ours == pytest.approx(model, abs=1e-9)


# random plans are often over the budget once the climb and landing count: they are assumed
# away, which may trip hypothesis's filter health check on an unlucky draw
@settings(max_examples=25, suppress_health_check=[HealthCheck.filter_too_much])
@given(problems(max_n=5), st.data(), st.sampled_from(["ardupilot", "px4"]))
def test_agreement_holds_for_random_plans(
    problem: Problem, data: st.DataObject, firmware: str
) -> None:
    doc = problem.to_dict()
    doc["timing"] = "flight"
    doc["flight"] = {
        "firmware": firmware,
        "min_hold_s": data.draw(st.sampled_from([0.0, 2.0, 3.7])),
    }
    p = problem_from_dict(doc)
    order, speeds = draw_order_and_speeds(data, p)
    plan = uavplan.evaluate(p, order, speeds)
    assume(plan.feasible)
    # the flight model takes points closer than SAME_PLACE_M for one place (no leg flown),
    # and the mission stores positions at 1e-7 degrees: a leg shorter than that is flown as
    # no leg at all, which the plan (judging the exact distance) cannot know
    assume(all(g.distance_m >= SAME_PLACE_M for g in plan.legs))
    assert p.flight is not None
    model = flown_by_the_model(plan, firmware, p.flight.min_hold_s)
    # positions pass through degrees x 1e7 (about 1 cm) in the mission: a few ms per leg,
    # up to a tenth of a second on the centimetre legs random problems make
    assert [s.arrive_s for s in plan.stops] + [plan.duration_s] == pytest.approx(model, abs=0.2)
    # energy adds up leg by leg, and deadlines are judged on the flight-model arrivals
    total = sum(g.energy_wh + g.hover_energy_wh for g in plan.legs)
    assert total == pytest.approx(plan.energy_wh, rel=1e-12)
    assert all(s.met == (s.arrive_s <= s.deadline_s) for s in plan.stops)


def test_flight_timing_costs_time_and_energy_and_misses_a_deadline() -> None:
    cruise = uavplan.evaluate(problem_from_dict(campus_doc()), GOLDEN["order"], GOLDEN["speeds_ms"])
    p = problem_from_dict(campus_doc(timing="flight", flight={"firmware": "ardupilot"}))
    flight = uavplan.evaluate(p, GOLDEN["order"], GOLDEN["speeds_ms"])
    assert all(
        f.arrive_s > c.arrive_s + 10 for f, c in zip(flight.stops, cruise.stops, strict=True)
    )
    assert flight.energy_wh > cruise.energy_wh
    assert flight.missed > cruise.missed  # parkers-piece, as in the SITL flight
    assert not next(s for s in flight.stops if s.id == "parkers-piece").met


def test_cruise_plans_are_unchanged() -> None:
    p = uavplan.load_problem(EXAMPLES / "campus_deliveries.json")
    assert p.timing == "cruise" and p.flight is None
    plan = uavplan.evaluate(p, GOLDEN["order"], GOLDEN["speeds_ms"])
    doc = plan.to_dict()
    assert doc["timing"] == "cruise" and "flight" not in doc
    first = plan.legs[0]
    assert first.depart_s == 0.0
    assert first.arrive_s == first.distance_m / first.speed_ms


def test_plan_json_names_the_flight_model() -> None:
    p = problem_from_dict(campus_doc(timing="flight", flight={"firmware": "px4"}))
    doc = uavplan.evaluate(p, GOLDEN["order"], GOLDEN["speeds_ms"]).to_dict()
    assert doc["timing"] == "flight"
    assert doc["flight"]["firmware"] == "px4" and doc["flight"]["min_hold_s"] == 2.0
    assert doc["flight"]["quantities"]["accel_ms2"] == 3.0  # MPC_ACC_HOR
    again = problem_from_dict(p.to_dict())
    assert again.timing == "flight" and again.flight is not None
    assert again.flight.params.values == p.flight.params.values


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"timing": "flight"}, "flight: missing; flight timing needs the autopilot"),
        ({"timing": "warp"}, "timing: unknown 'warp'"),
        ({"timing": "flight", "flight": {}}, "flight.firmware: missing"),
        ({"timing": "flight", "flight": {"firmware": "px4", "min_hold_s": -1}}, "min_hold_s"),
        (
            {"timing": "flight", "flight": {"firmware": "px4", "params": {"MPC_ACC_HOR": 0}}},
            "flight.accel_ms2: must be positive",
        ),
    ],
)
def test_bad_flight_timing_is_one_line(changes: dict[str, Any], message: str) -> None:
    with pytest.raises(ProblemError, match=message.replace(".", r"\.").replace("(", r"\(")):
        problem_from_dict(campus_doc(**changes))


def test_export_must_match_the_model_that_timed_the_plan(tmp_path: Path) -> None:
    p = problem_from_dict(campus_doc(timing="flight", flight={"firmware": "px4"}))
    plan = uavplan.evaluate(p, GOLDEN["order"], GOLDEN["speeds_ms"])
    with pytest.raises(FormatError, match="timed for px4"):
        to_json(plan, MissionOptions(firmware="ardupilot"))
    with pytest.raises(FormatError, match="--min-hold: 3 s, but the plan counted 2 s"):
        to_json(plan, MissionOptions(firmware="px4", min_hold_s=3.0))
    with pytest.raises(FormatError, match="WPL file is ArduPilot's"):
        to_wpl_text(plan, MissionOptions(firmware=None))
    # the firmware defaults to the plan's: -f mavlink without --firmware is fine here
    problem_path = tmp_path / "p.json"
    problem_path.write_text(json.dumps(p.to_dict()))
    plan_path = tmp_path / "plan.json"
    plan_path.write_text(json.dumps(plan.to_dict()))
    args = ["export", str(plan_path), "--problem", str(problem_path), "-f", "mavlink"]
    assert main(args) == 0
    assert main([*args, "--firmware", "ardupilot"]) == 2


def test_exact_proves_its_optimum_under_flight_timing() -> None:
    """The solvers plan with the flight model, so exact's proof holds under flight timing:
    no plan found by a heuristic is better than exact's."""
    p = problem_from_dict(campus_doc(timing="flight", flight={"firmware": "ardupilot"}))
    best = uavplan.solve(p, "exact", time_limit_s=60.0)
    assert best.optimal and best.feasible and best.stats["status"] == "optimal"
    for method in ("greedy", "anneal", "ils"):
        other = uavplan.solve(p, method, time_limit_s=60.0)
        assert other.feasible and not other.optimal
        assert best.objective[:2] <= other.objective[:2]
    # its plan JSON is read back as the proven optimum it is
    assert plan_from_dict(best.to_dict(), p).optimal


def test_plan_command_on_a_flight_timed_problem(tmp_path: Path) -> None:
    problem = tmp_path / "p.json"
    problem.write_text(json.dumps(campus_doc(timing="flight", flight={"firmware": "px4"})))
    out = tmp_path / "plan.json"
    assert main(["plan", str(problem), "-o", str(out), "--time-limit", "0.5"]) == 0
    doc = json.loads(out.read_text())
    assert doc["timing"] == "flight" and doc["flight"]["firmware"] == "px4"
    assert "optimised_under" not in doc["stats"] and doc["feasible"] is True
    again = uavplan.evaluate(
        problem_from_dict(json.loads(problem.read_text())),
        doc["order"],
        [g["speed_ms"] for g in doc["legs"]],
    )
    assert again.energy_wh == doc["energy_wh"] and again.missed == doc["missed"]
    assert main(["export", str(out), "--problem", str(problem), "-f", "mavlink"]) == 0


def test_a_profile_may_carry_the_flight_model(tmp_path: Path) -> None:
    prof = json.loads(
        (Path(uavplan.__file__).parent / "power" / "profiles" / "quad-1kg.json").read_text()
    )
    prof["flight"] = {"firmware": "px4", "min_hold_s": 1.0}
    path = tmp_path / "quad-px4.json"
    path.write_text(json.dumps(prof))
    doc = campus_doc(timing="flight")
    doc["drone"] = {"profile": str(path), "battery_wh": 80.0}
    p = problem_from_dict(doc)
    assert p.flight is not None and p.flight.firmware == "px4" and p.flight.min_hold_s == 1.0
    # the problem's own flight section wins
    doc["flight"] = {"firmware": "ardupilot"}
    q = problem_from_dict(doc)
    assert q.flight is not None and q.flight.firmware == "ardupilot"
