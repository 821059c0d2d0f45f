"""Start states: a plan that begins in flight (position, clock, parcels and energy on board).

Every solver honours the start state and ``exact`` stays exact; the evaluator flies the first
leg from the start position; a start at the depot at t = 0 with the departure charge changes
nothing; the ``start`` object round-trips through JSON and bad values are refused in one line.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tests.helpers import (
    EXAMPLES,
    assert_exact_equals_brute,
    local_problem,
    run_cli,
    run_pure_python,
)
from tests.helpers import assert_consistent as assert_plan_consistent
from tests.strategies import problems
from tests.test_pure_python import SCRIPT as PURE_SCRIPT
from uavplan.formats import FormatError
from uavplan.formats.export import export
from uavplan.formats.mission import MissionOptions
from uavplan.problem import Problem, ProblemError, Start, direct_return, problem_from_dict
from uavplan.schedule import Plan, evaluate
from uavplan.solvers import METHODS as ALL_METHODS
from uavplan.solvers import solve

METHODS = list(ALL_METHODS)
"""Every registered solver and ``auto``."""


@st.composite
def started(draw: st.DrawFn, max_n: int = 6, min_n: int = 1) -> Problem:
    """A random problem of :func:`tests.conftest.problems` given a random start state:
    anywhere in the area, at a clock time that may be past some deadlines, with extra
    parcels on board and part of the battery left. States that validation refuses (the
    way home does not fit, too heavy) are discarded."""
    base = draw(problems(max_n=max_n, min_n=min_n))
    coord = st.floats(-1500, 1500, allow_nan=False)
    d = base.drone
    start = Start(
        x_m=draw(coord),
        y_m=draw(coord),
        time_s=draw(st.floats(0, 600, allow_nan=False)),
        carried_kg=draw(st.sampled_from([0.0, 0.0, 0.02, 0.1])),
        energy_wh=d.battery_wh * draw(st.floats(0.2, 1.0)),
    )
    try:
        return base.replace(start=start)
    except ProblemError:
        assume(False)
        raise  # pragma: no cover - assume(False) does not return


def assert_consistent(problem: Problem, plan: Plan) -> None:
    """Feasible, on the speed levels, equal to a fresh evaluation, and flown from the start."""
    assert problem.start is not None
    assert_plan_consistent(problem, plan)
    first, last = plan.legs[0], plan.legs[-1]
    assert first.from_id == "start" and last.to_id == "depot"
    assert first.depart_s == problem.start.time_s
    assert first.mass_kg == pytest.approx(problem.takeoff_mass_kg)
    s = problem.start
    if plan.order:
        w = next(w for w in problem.waypoints if w.id == plan.order[0])
        assert first.distance_m == pytest.approx(math.hypot(w.x_m - s.x_m, w.y_m - s.y_m))
    else:
        assert first.distance_m == pytest.approx(math.hypot(s.x_m, s.y_m))
    assert plan.remaining_wh == pytest.approx(s.energy_wh - plan.energy_wh)


@given(started(max_n=6))
@settings(max_examples=30)
def test_every_solver_honours_a_random_start_state(problem: Problem) -> None:
    for method in METHODS:
        plan = solve(problem, method, time_limit_s=20.0, seed=1)
        assert_consistent(problem, plan)


@given(started(max_n=6, min_n=2))
@settings(max_examples=25)
def test_exact_equals_brute_force_with_a_start_state(problem: Problem) -> None:
    assert_exact_equals_brute(problem)


@given(problems(max_n=6))
@settings(max_examples=20)
def test_a_start_at_the_depot_at_departure_changes_nothing(problem: Problem) -> None:
    d = problem.drone
    at_depot = problem.replace(
        start=Start(x_m=0.0, y_m=0.0, energy_wh=d.battery_wh * d.initial_charge)
    )
    assert at_depot.energy_budget_wh == problem.energy_budget_wh
    for method in METHODS:
        a = solve(problem, method, time_limit_s=20.0, seed=2)
        b = solve(at_depot, method, time_limit_s=20.0, seed=2)
        assert (b.order, b.speeds_ms, b.skipped) == (a.order, a.speeds_ms, a.skipped)
        assert (b.met, b.missed, b.energy_wh, b.duration_s) == (
            a.met,
            a.missed,
            a.energy_wh,
            a.duration_s,
        )
        assert b.stops == a.stops
        assert b.legs[0].from_id == "start" and a.legs[0].from_id == "depot"
        assert [g.to_dict() | {"from": ""} for g in b.legs] == [
            g.to_dict() | {"from": ""} for g in a.legs
        ]


def test_the_first_leg_flies_from_the_start_on_the_problem_clock() -> None:
    base = local_problem(
        [
            {
                "id": "east",
                "x_m": 300.0,
                "y_m": 0.0,
                "payload_kg": 0.1,
                "deadline_s": 5000.0,
                "app": "a",
            },
            {
                "id": "late",
                "x_m": 300.0,
                "y_m": 400.0,
                "payload_kg": 0.0,
                "deadline_s": 100.0,
                "app": "b",
            },
        ]
    )
    start = Start(x_m=300.0, y_m=400.0, time_s=120.0, carried_kg=0.05, energy_wh=20.0)
    p = base.replace(start=start)
    v = 8.0
    plan = evaluate(p, ["late", "east"], [v, v, v])
    d = p.drone
    m0 = d.empty_mass_kg + 0.1 + 0.05
    assert p.takeoff_mass_kg == pytest.approx(m0)
    assert [(g.from_id, g.to_id) for g in plan.legs] == [
        ("start", "late"),
        ("late", "east"),
        ("east", "depot"),
    ]
    assert [g.distance_m for g in plan.legs] == pytest.approx([0.0, 400.0, 300.0])
    assert [g.depart_s for g in plan.legs] == pytest.approx([120.0, 120.0, 120.0 + 400 / v])
    # "late" is reached at once but its deadline passed before the start: a certain miss
    assert plan.stops[0].arrive_s == 120.0 and not plan.stops[0].met
    assert plan.stops[1].met and plan.stops[1].arrive_s == pytest.approx(120.0 + 400 / v)
    masses = [g.mass_kg for g in plan.legs]
    assert masses == pytest.approx([m0, m0, m0 - 0.1])
    expected = sum(
        float(d.power.power_w(g.mass_kg, v)) * g.distance_m / v / 3600.0 for g in plan.legs
    )
    assert plan.energy_wh == pytest.approx(expected, rel=1e-12)
    assert plan.duration_s == pytest.approx(700.0 / v)
    assert plan.energy_budget_wh == pytest.approx(20.0 - d.reserve_wh)
    assert plan.remaining_wh == pytest.approx(20.0 - plan.energy_wh)


def test_the_plan_that_visits_nothing_flies_home_and_costs_that_leg() -> None:
    p = local_problem(
        [{"id": "w", "x_m": 100.0, "y_m": 0.0, "payload_kg": 0.0, "deadline_s": 10.0, "app": "a"}]
    ).replace(start=Start(x_m=0.0, y_m=800.0, energy_wh=25.0))
    v, e_home = direct_return(p)
    plan = evaluate(p, [], [v])
    assert plan.feasible and plan.skipped == ("w",)
    assert [(g.from_id, g.to_id) for g in plan.legs] == [("start", "depot")]
    assert plan.legs[0].distance_m == pytest.approx(800.0)
    assert plan.energy_wh == e_home > 0
    # no cheaper speed level exists for that leg
    for level in p.drone.speed_levels_ms:
        other = evaluate(p, [], [float(level)])
        assert not other.feasible or other.energy_wh >= plan.energy_wh - 1e-12


def test_solvers_fall_back_to_flying_home_when_no_visit_fits() -> None:
    # far from the depot, with just enough energy to fly straight home: no waypoint fits
    base = local_problem(
        [
            {
                "id": "w",
                "x_m": -1500.0,
                "y_m": 0.0,
                "payload_kg": 0.0,
                "deadline_s": 900.0,
                "app": "a",
            }
        ]
    )
    probe = base.replace(start=Start(x_m=1500.0, y_m=0.0, energy_wh=base.drone.battery_wh))
    _, e_home = direct_return(probe)
    energy = e_home + base.drone.reserve_wh + 0.01
    p = base.replace(start=Start(x_m=1500.0, y_m=0.0, energy_wh=energy))
    for method in METHODS:
        plan = solve(p, method, time_limit_s=5.0)
        assert plan.order == () and plan.feasible
        assert plan.energy_wh == pytest.approx(e_home)
        if method in ("brute", "exact"):
            assert plan.optimal


def test_a_passed_deadline_is_a_certain_miss_for_every_solver() -> None:
    base = local_problem(
        [
            {
                "id": "passed",
                "x_m": 200.0,
                "y_m": 0.0,
                "payload_kg": 0.05,
                "deadline_s": 50.0,
                "app": "a",
            },
            {
                "id": "open",
                "x_m": 0.0,
                "y_m": 200.0,
                "payload_kg": 0.05,
                "deadline_s": 900.0,
                "app": "b",
            },
        ]
    )
    p = base.replace(start=Start(x_m=100.0, y_m=100.0, time_s=60.0, energy_wh=20.0))
    for method in METHODS:
        plan = solve(p, method, time_limit_s=5.0)
        met = {s.id: s.met for s in plan.stops}
        assert met.get("passed") is not True
        assert met.get("open") is True
        assert all(s.arrive_s >= 60.0 for s in plan.stops)


def test_start_round_trips_through_json(campus: Problem, tmp_path: Path) -> None:
    for base in (
        campus,
        local_problem(
            [
                {
                    "id": "w",
                    "x_m": 100.0,
                    "y_m": 50.0,
                    "payload_kg": 0.1,
                    "deadline_s": 300.0,
                    "app": "a",
                }
            ]
        ),
    ):
        assert "start" not in base.to_dict()
        doc = base.to_dict()
        if base.frame == "wgs84":
            doc["start"] = {
                "lat": 52.2,
                "lon": 0.115,
                "time_s": 30.5,
                "carried_kg": 0.02,
                "energy_wh": 30.0,
            }
        else:
            doc["start"] = {
                "x_m": -120.0,
                "y_m": 80.0,
                "time_s": 30.5,
                "carried_kg": 0.02,
                "energy_wh": 30.0,
            }
        p = problem_from_dict(doc)
        assert p.start is not None and p.start.time_s == 30.5
        assert p.to_dict() == doc
        path = tmp_path / f"{base.frame}.json"
        path.write_text(json.dumps(p.to_dict()))
        again = problem_from_dict(json.loads(path.read_text()))
        assert again.start == p.start and again.waypoints == p.waypoints
        assert (again.leg_distances_m == p.leg_distances_m).all()
        plan = solve(again, "exact", time_limit_s=10.0).to_dict()
        assert plan["start"] == doc["start"]
        assert plan["legs"][0]["from"] == "start"
        assert plan["energy_budget_wh"] == pytest.approx(30.0 - p.drone.reserve_wh)


def test_a_local_start_is_relative_to_the_depot() -> None:
    doc = {
        "name": "offset",
        "depot": {"x_m": 1000.0, "y_m": 2000.0},
        "waypoints": [
            {
                "id": "w",
                "x_m": 1100.0,
                "y_m": 2000.0,
                "payload_kg": 0.0,
                "deadline_s": 300.0,
                "app": "a",
            }
        ],
        "drone": "quad-1kg",
        "start": {"x_m": 1000.0, "y_m": 2300.0, "energy_wh": 30.0},
    }
    p = problem_from_dict(doc)
    assert p.start == Start(x_m=0.0, y_m=300.0, energy_wh=30.0)
    assert p.leg_distances_m[0, 0] == pytest.approx(300.0)
    assert p.leg_distances_m[0, 1] == pytest.approx(math.hypot(100.0, 300.0))
    assert p.leg_distances_m[1, 0] == pytest.approx(100.0)
    assert not p.leg_distances_m.flags.writeable


BASE: dict[str, Any] = {
    "name": "p",
    "depot": {"x_m": 0.0, "y_m": 0.0},
    "waypoints": [
        {"id": "w", "x_m": 100.0, "y_m": 0.0, "payload_kg": 0.1, "deadline_s": 300.0, "app": "a"}
    ],
    "drone": "quad-1kg",
    "start": {"x_m": 50.0, "y_m": 50.0, "time_s": 10.0, "carried_kg": 0.0, "energy_wh": 30.0},
}


def _with(change: dict[str, Any], drop: str | None = None) -> dict[str, Any]:
    doc = copy.deepcopy(BASE)
    doc["start"].update(change)
    if drop:
        del doc["start"][drop]
    return doc


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        (_with({"time_s": -1.0}), "start.time_s: must be >= 0"),
        (_with({"carried_kg": -0.1}), "start.carried_kg: must be >= 0"),
        (_with({"carried_kg": 5.0}), "start.carried_kg: take-off mass"),
        (_with({"energy_wh": 0.0}), "start.energy_wh: must be > 0"),
        (_with({"energy_wh": 1e4}), "start.energy_wh: 10000 Wh exceeds the battery"),
        (_with({"energy_wh": 1.0}), "start.energy_wh: 1.00 Wh left does not exceed the reserve"),
        (_with({"energy_wh": "full"}), "start.energy_wh: must be a number"),
        (_with({}, drop="energy_wh"), "start.energy_wh: missing"),
        (_with({}, drop="x_m"), "start.x_m: missing"),
        (_with({"speed": 3}), "start.speed: unknown field"),
        (_with({"lat": 52.0, "lon": 0.1}), "start: give lat/lon or x_m/y_m, not both"),
        ({**BASE, "start": [1, 2]}, "start: must be a JSON object"),
        (
            {**BASE, "start": {"lat": 52.0, "lon": 0.1, "energy_wh": 30.0}},
            "start: position in wgs84 but the depot is in local",
        ),
        (_with({"x_m": 1e6}), "start.energy_wh: 30.00 Wh left, but flying straight home needs"),
        (_with({"x_m": 2e7}), "start.x_m: must be within"),
        (
            {**BASE, "waypoints": [{**BASE["waypoints"][0], "id": "start"}]},
            "waypoints[0].id: 'start' is reserved",
        ),
    ],
)
def test_bad_start_states_are_refused_in_one_line(doc: dict[str, Any], message: str) -> None:
    with pytest.raises(ProblemError) as err:
        problem_from_dict(doc)
    text = str(err.value)
    assert text.startswith(message), text
    assert "\n" not in text


def test_start_built_in_python_is_validated_too() -> None:
    p = problem_from_dict({k: v for k, v in BASE.items() if k != "start"})
    with pytest.raises(ProblemError, match=r"^start\.time_s: must be a finite number"):
        p.replace(start=Start(x_m=0.0, y_m=0.0, energy_wh=30.0, time_s=math.nan))
    with pytest.raises(ProblemError, match=r"^start\.y_m: .* beyond the"):
        p.replace(start=Start(x_m=0.0, y_m=6e7, energy_wh=30.0))
    # without a start, a waypoint may be called "start"
    named = {**BASE, "waypoints": [{**BASE["waypoints"][0], "id": "start"}]}
    del named["start"]
    assert problem_from_dict(named).waypoints[0].id == "start"


def test_exports_refuse_a_plan_that_begins_in_flight(tmp_path: Path) -> None:
    p = problem_from_dict(BASE)
    plan = solve(p, "greedy")
    for fmt in ("qgc", "wpl", "mavlink", "geojson", "html", "png"):
        with pytest.raises(FormatError, match="has a start state") as err:
            export(plan, fmt, MissionOptions(origin=(52.0, 0.1)), tmp_path / f"out.{fmt}")
        assert "\n" not in str(err.value)
        assert not (tmp_path / f"out.{fmt}").exists()


def test_cli_plans_a_start_state_problem(tmp_path: Path) -> None:
    path = tmp_path / "replan.json"
    path.write_text(json.dumps(BASE))
    res = run_cli("plan", str(path), "--json", "--method", "exact")
    assert res.code == 0
    doc = res.json()
    assert doc["start"]["time_s"] == 10.0 and doc["legs"][0]["from"] == "start"
    assert doc["legs"][0]["depart_s"] == 10.0
    res = run_cli("plan", str(path))
    assert res.code == 0
    assert "at the start" in res.out
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(_with({"time_s": -5})))
    res = run_cli("plan", str(bad))
    assert res.code == 2
    err = res.err
    assert "start.time_s: must be >= 0" in err and "Traceback" not in err


def test_shipped_examples_have_no_start_state() -> None:
    for f in EXAMPLES.glob("*.json"):
        assert "start" not in json.loads(f.read_text())


def test_pure_python_honours_a_start_state(tmp_path: Path) -> None:
    doc = json.loads((EXAMPLES / "five_stops_local.json").read_text())
    doc["start"] = {
        "x_m": 250.0,
        "y_m": -180.0,
        "time_s": 45.0,
        "carried_kg": 0.03,
        "energy_wh": 20.0,
    }
    f = tmp_path / "replan.json"
    f.write_text(json.dumps(doc))
    pure = run_pure_python(PURE_SCRIPT, str(f))
    assert pure["numba"] is False
    p = problem_from_dict(doc)
    for m in ("greedy", "anneal", "exact", "brute"):
        opts = {"iterations": 400} if m == "anneal" else {}
        plan = solve(p, m, time_limit_s=120, seed=4, **opts)
        assert plan.order, m
        order, speeds, energy, optimal = pure[m]
        assert (order, speeds, optimal) == (list(plan.order), list(plan.speeds_ms), plan.optimal), m
        assert energy == pytest.approx(plan.energy_wh, rel=1e-12), m


def test_flight_timing_from_a_start_state_has_no_take_off() -> None:
    doc = {k: v for k, v in BASE.items() if k != "start"}
    doc = {**doc, "timing": "flight", "flight": {"firmware": "ardupilot"}}
    grounded = problem_from_dict(doc)
    d = grounded.drone
    airborne = problem_from_dict(
        {**doc, "start": {"x_m": 0.0, "y_m": 0.0, "energy_wh": d.battery_wh * d.initial_charge}}
    )
    a = evaluate(grounded, ["w"], [8.0, 8.0])
    b = evaluate(airborne, ["w"], [8.0, 8.0])
    # from the depot the first leg waits for the climb and pays for it; in the air it does not
    assert a.legs[0].depart_s > 0 and b.legs[0].depart_s == 0.0
    assert a.legs[0].energy_wh > b.legs[0].energy_wh
    assert [g.energy_wh for g in a.legs[1:]] == [g.energy_wh for g in b.legs[1:]]
    assert a.duration_s - b.duration_s == pytest.approx(a.legs[0].depart_s)


def test_the_way_home_is_checked_under_the_problems_timing() -> None:
    """A start whose straight flight home fits by l / V but not once the flight model's
    ramps, hover and landing count is refused under flight timing (one line naming the
    field), so that the plan visiting nothing stays a feasible fallback for every solver."""
    from uavplan.errors import ProblemError
    from uavplan.flight.planning import with_timing
    from uavplan.problem import direct_return, problem_from_dict
    from uavplan.schedule import evaluate

    doc: dict[str, Any] = {
        "name": "home",
        "depot": {"x_m": 0, "y_m": 0},
        "waypoints": [
            {"id": "w0", "x_m": 0, "y_m": 0, "payload_kg": 0.1, "deadline_s": 9, "app": "a"}
        ],
        "drone": {"profile": "quad-1kg"},
        "start": {"x_m": 0.0, "y_m": 796.0, "time_s": 0.0, "energy_wh": 30.0},
    }
    cruise = problem_from_dict(doc)
    reserve = cruise.drone.reserve_wh
    _, e_cruise = direct_return(cruise)
    doc["start"]["energy_wh"] = reserve + e_cruise * 1.01  # fits by l / V only
    fits = problem_from_dict(doc)
    assert direct_return(fits)[1] <= fits.energy_budget_wh
    with pytest.raises(ProblemError, match=r"start\.energy_wh") as err:
        with_timing(fits, "flight", "ardupilot")
    assert "\n" not in str(err.value)
    doc["start"]["energy_wh"] = reserve + 6.0
    flown = with_timing(problem_from_dict(doc), "flight", "ardupilot")
    v, e_home = direct_return(flown)
    nothing = evaluate(flown, [], [v])
    assert nothing.feasible and nothing.energy_wh == e_home > e_cruise
    # without a start state the take-off and landing alone must fit under flight timing
    del doc["start"]
    doc["drone"] = {"profile": "quad-1kg", "battery_wh": 0.05, "reserve_wh": 0.0}
    with pytest.raises(ProblemError, match="take-off and landing"):
        with_timing(problem_from_dict(doc), "flight", "px4")
