"""Mission exports (QGroundControl .plan, QGC WPL 110, MAVLink items), checked by independent
readers: MAVSDK 4's QGroundControl importer and pymavlink's waypoint loader."""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import uavplan
from tests.helpers import DATA, EXAMPLES, rounded, run_cli
from tests.strategies import draw_order_and_speeds, problems
from uavplan.cli import main
from uavplan.formats import mavlink_items as mi
from uavplan.formats import qgc, wpl
from uavplan.formats.mission import FormatError, MissionOptions
from uavplan.problem import Problem
from uavplan.schedule import Plan

ORIGIN = (52.2, 0.12)
CAMPUS_ORDER = [
    "kings-college",
    "castle-hill",
    "parkers-piece",
    "railway-station",
    "botanic-garden",
]


def campus_plan(campus: Problem) -> Plan:
    """A fixed plan of the campus example (order and speeds given, judged by the evaluator)."""
    speeds = [8.0, 7.0, 8.0, 6.0, 8.0, 7.5]
    return uavplan.evaluate(campus, CAMPUS_ORDER, speeds)


# -- MAVSDK: a ground-station instance fed one autopilot heartbeat over a raw connection ---


@pytest.fixture(scope="module")
def mavsdk_mission_raw() -> Iterator[Any]:
    """MAVSDK's MissionRaw plugin on a system discovered from a pymavlink heartbeat (no
    sockets: MAVSDK's ``raw://`` connection takes the bytes directly)."""
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.plugins.mission_raw.mission_raw import MissionRaw
    from pymavlink.dialects.v20 import common as mav

    sdk = mavsdk.Mavsdk(
        mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
    )
    sdk.add_any_connection("raw://")
    sdk.subscribe_raw_bytes_to_be_sent(lambda _b: None)

    class Sink:
        buf = b""

        def write(self, b: bytes) -> None:
            self.buf += b

    sink = Sink()
    link = mav.MAVLink(sink, srcSystem=1, srcComponent=1)
    system = None
    for _ in range(40):
        sink.buf = b""
        link.heartbeat_send(
            mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, mav.MAV_STATE_STANDBY
        )
        sdk.pass_received_raw_bytes(sink.buf)
        system = sdk.first_autopilot(0.1)
        if system is not None:
            break
        time.sleep(0.05)
    assert system is not None, "MAVSDK did not discover the heartbeat's autopilot"
    yield MissionRaw(system)


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or abs(a - b) <= 1e-5 * max(1.0, abs(a))


def _float_frame(frame: int) -> int:
    return (
        mi.MAV_FRAME_GLOBAL_RELATIVE_ALT if frame == mi.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT else frame
    )


def assert_items_equal(ours: list[mi.MissionItem], theirs: list[Any], seq_offset: int = 0) -> None:
    """Item by item: MAVSDK/pymavlink items against ours (frame 6 == its float alias 3)."""
    assert len(theirs) == len(ours)
    for a, b in zip(ours, theirs, strict=True):
        assert b.seq == a.seq + seq_offset
        assert b.command == a.command
        assert b.frame == _float_frame(a.frame)
        assert b.autocontinue == a.autocontinue
        for k in ("param1", "param2", "param3", "param4"):
            assert _same(getattr(a, k), getattr(b, k)), (a, k, getattr(b, k))
        bx, by = b.x, b.y
        if isinstance(bx, float) and a.is_position:  # float form: degrees
            bx, by = round(bx * 1e7), round(by * 1e7)
        assert (int(bx), int(by)) == (a.x, a.y)
        assert _same(a.z, float(b.z))


def test_mavlink_numbers_match_pymavlink() -> None:
    from pymavlink import mavutil

    m = mavutil.mavlink
    for name in (
        "MAV_FRAME_GLOBAL",
        "MAV_FRAME_MISSION",
        "MAV_FRAME_GLOBAL_RELATIVE_ALT",
        "MAV_FRAME_GLOBAL_RELATIVE_ALT_INT",
        "MAV_CMD_NAV_WAYPOINT",
        "MAV_CMD_NAV_RETURN_TO_LAUNCH",
        "MAV_CMD_NAV_TAKEOFF",
        "MAV_CMD_DO_CHANGE_SPEED",
        "MAV_CMD_DO_SET_SERVO",
        "MAV_CMD_DO_GRIPPER",
        "MAV_CMD_DO_WINCH",
    ):
        assert getattr(mi, name) == getattr(m, name), name
    assert mi.GRIPPER_ACTION_RELEASE == m.GRIPPER_ACTION_RELEASE
    assert mi.GRIPPER_ACTION_GRAB == m.GRIPPER_ACTION_GRAB
    assert mi.WINCH_DELIVER == m.WINCH_DELIVER


def test_mission_items_follow_the_plan(campus: Problem) -> None:
    plan = campus_plan(campus)
    items = mi.mission_items(plan, MissionOptions(altitude_m=40.0))
    assert [it.seq for it in items] == list(range(len(items)))
    assert items[0].command == mi.MAV_CMD_NAV_TAKEOFF and items[0].current == 1
    assert all(it.current == 0 for it in items[1:])
    # the return: a mission leg to the depot at the planned speed, then a landing there
    assert [it.command for it in items[-3:]] == [
        mi.MAV_CMD_DO_CHANGE_SPEED,
        mi.MAV_CMD_NAV_WAYPOINT,
        mi.MAV_CMD_NAV_LAND,
    ]
    assert items[-3].param2 == plan.legs[-1].speed_ms
    depot = (round(campus.depot.lat * 1e7), round(campus.depot.lon * 1e7))  # type: ignore[operator]
    assert (items[-2].x, items[-2].y) == depot == (items[-1].x, items[-1].y)
    assert items[-1].z == 0.0 and items[-2].param1 == 0.0
    assert not any(it.command == mi.MAV_CMD_NAV_RETURN_TO_LAUNCH for it in items)
    wps = [it for it in items if it.command == mi.MAV_CMD_NAV_WAYPOINT][:-1]
    assert len(wps) == len(plan.stops)
    by_id = {w.id: w for w in campus.waypoints}
    bays = {b.id: b for b in campus.payload_bays}
    for it, stop in zip(wps, plan.stops, strict=True):
        w = by_id[stop.id]
        assert w.lat is not None and w.lon is not None
        assert (it.x, it.y) == (round(w.lat * 1e7), round(w.lon * 1e7))
        assert it.frame == mi.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT and it.z == 40.0
        # arrive with a zero hold, release, then hover at the same place
        assert it.param1 == 0.0
        k = items.index(it)
        action, loiter = items[k + 1], items[k + 2]
        assert loiter.command == mi.MAV_CMD_NAV_LOITER_TIME
        assert (loiter.x, loiter.y, loiter.z) == (it.x, it.y, it.z)
        assert loiter.param1 == max(stop.service_s, 2.0)
        if stop.payload_kg > 0:  # this parcel's own bay opens
            assert w.bay is not None
            assert (action.command, action.param1, action.param2) == (
                mi.MAV_CMD_DO_SET_SERVO,
                bays[w.bay].channel,
                bays[w.bay].pwm,
            )
        else:  # the pickup: the gripper grabs
            assert (action.command, action.param2) == (
                mi.MAV_CMD_DO_GRIPPER,
                mi.GRIPPER_ACTION_GRAB,
            )
    # one DO_CHANGE_SPEED before each leg, with that leg's planned speed
    speeds = [it.param2 for it in items if it.command == mi.MAV_CMD_DO_CHANGE_SPEED]
    assert speeds == [leg.speed_ms for leg in plan.legs]
    for k, it in enumerate(items):
        if it.command == mi.MAV_CMD_NAV_WAYPOINT:
            assert items[k - 1].command == mi.MAV_CMD_DO_CHANGE_SPEED
    # every servo opens once
    servos = [it.param1 for it in items if it.command == mi.MAV_CMD_DO_SET_SERVO]
    assert len(servos) == len(set(servos)) == sum(s.payload_kg > 0 for s in plan.stops)


def test_hover_rounds_up_to_whole_seconds_for_ardupilot(campus: Problem) -> None:
    wps = tuple(dataclasses.replace(w, service_s=12.3) for w in campus.waypoints)
    plan = campus_plan(campus.replace(waypoints=wps))
    for firmware, want in (("ardupilot", 13.0), ("px4", 12.3)):
        items = mi.mission_items(plan, MissionOptions(firmware=firmware))
        loiters = {it.param1 for it in items if it.command == mi.MAV_CMD_NAV_LOITER_TIME}
        assert loiters and all(x == pytest.approx(want) for x in loiters)


def _without_bays(problem: Problem) -> Problem:
    wps = tuple(dataclasses.replace(w, bay=None) for w in problem.waypoints)
    return problem.replace(waypoints=wps, payload_bays=())


@pytest.mark.parametrize(
    ("release", "command"),
    [
        ("gripper", mi.MAV_CMD_DO_GRIPPER),
        ("winch", mi.MAV_CMD_DO_WINCH),
        ("servo", mi.MAV_CMD_DO_SET_SERVO),
        ("none", None),
    ],
)
def test_release_actions(campus: Problem, release: str, command: int | None) -> None:
    """Without bays, one gripper, servo or winch hook cannot release several parcels (each
    holds one): refused; a single delivery may use any release."""
    bare = _without_bays(campus)
    plan = campus_plan(bare)
    options = MissionOptions(release=release)
    deliveries = sum(1 for s in plan.stops if s.payload_kg > 0)
    assert deliveries > 1
    if release in ("gripper", "servo", "winch"):
        with pytest.raises(FormatError, match=f"--release {release}: {deliveries} deliveries"):
            mi.mission_items(plan, options)
        plan = uavplan.evaluate(bare, ["kings-college"], [8.0, 8.0])
        deliveries = 1
    items = mi.mission_items(plan, options)
    actions = [
        it
        for it in items
        if it.command in (mi.MAV_CMD_DO_GRIPPER, mi.MAV_CMD_DO_WINCH, mi.MAV_CMD_DO_SET_SERVO)
    ]
    if command is None:
        assert actions == []
    else:
        released = [
            a
            for a in actions
            if a.command == command and not (command == mi.MAV_CMD_DO_GRIPPER and a.param2 == 1)
        ]
        assert len(released) == deliveries
    if release == "winch":
        assert all(a.param2 == mi.WINCH_DELIVER for a in actions)


def test_bays_must_each_hold_one_parcel(campus: Problem) -> None:
    wps = list(campus.waypoints)
    deliveries = [i for i, w in enumerate(wps) if w.payload_kg > 0]
    a, b = deliveries[:2]
    wps[b] = dataclasses.replace(wps[b], bay=wps[a].bay)
    shared = campus.replace(waypoints=tuple(wps))
    with pytest.raises(FormatError, match="holds one parcel"):
        mi.mission_items(campus_plan_all(shared), MissionOptions())
    fewer = campus.replace(
        waypoints=tuple(dataclasses.replace(w, bay=None) for w in campus.waypoints),
        payload_bays=campus.payload_bays[:2],
    )
    with pytest.raises(FormatError, match="7 deliveries in the plan but 2 bays"):
        mi.mission_items(campus_plan_all(fewer), MissionOptions())
    # a plan that skips the deliveries sharing a bay is fine
    full = campus_plan_all(shared)
    keep = [i for i in full.order if i != shared.waypoints[b].id]
    plan = uavplan.evaluate(shared, keep, [8.0] * (len(keep) + 1))
    assert plan.feasible and mi.mission_items(plan, MissionOptions())


def campus_plan_all(problem: Problem) -> Plan:
    """The stored optimal plan of the campus example (every waypoint)."""
    doc = json.loads((DATA / "golden" / "campus_deliveries.plan.json").read_text())
    return uavplan.evaluate(problem, doc["order"], doc["speeds_ms"])


def test_bays_in_the_problem_file_are_checked() -> None:
    doc = json.loads((EXAMPLES / "campus_deliveries.json").read_text())
    doc["waypoints"][0]["bay"] = "nope"
    with pytest.raises(uavplan.ProblemError, match=r"waypoints\[0\]\.bay: unknown bay 'nope'"):
        uavplan.problem_from_dict(doc)
    doc = json.loads((EXAMPLES / "campus_deliveries.json").read_text())
    doc["payload_bays"][0] = {"id": "x", "servo": 9}
    with pytest.raises(uavplan.ProblemError, match=r"payload_bays\[0\]\.pwm: missing"):
        uavplan.problem_from_dict(doc)
    # and they survive a round trip through the problem's JSON form
    problem = uavplan.load_problem(EXAMPLES / "campus_deliveries.json")
    again = uavplan.problem_from_dict(problem.to_dict())
    assert again.payload_bays == problem.payload_bays
    assert [w.bay for w in again.waypoints] == [w.bay for w in problem.waypoints]


def test_qgc_export_is_accepted_by_mavsdk(
    campus: Problem, mavsdk_mission_raw: Any, tmp_path: Path
) -> None:
    plan = campus_plan(campus)
    options = MissionOptions(altitude_m=35.0, min_hold_s=3.0)
    out = tmp_path / "campus.plan"
    res = run_cli(
        "export",
        str(_plan_json(plan, tmp_path)),
        "--problem",
        str(EXAMPLES / "campus_deliveries.json"),
        "--format",
        "qgc",
        "-o",
        str(out),
        "--altitude",
        "35",
        "--min-hold",
        "3",
    )
    assert res.code == 0
    imported = mavsdk_mission_raw.import_qgroundcontrol_mission(str(out))
    assert_items_equal(mi.mission_items(plan, options), imported.mission_items)
    doc = json.loads(out.read_text())
    m = doc["mission"]
    assert doc["fileType"] == "Plan" and doc["version"] == 1 and m["version"] == 2
    assert m["firmwareType"] == 12 and m["vehicleType"] == 2
    assert m["cruiseSpeed"] > 0 and m["hoverSpeed"] > 0
    assert m["plannedHomePosition"][:2] == [campus.depot.lat, campus.depot.lon]


def test_mavsdk_accepts_local_frame_export_with_origin(
    five_local: Problem, mavsdk_mission_raw: Any, tmp_path: Path
) -> None:
    plan = uavplan.solve(five_local, "greedy")
    options = MissionOptions(origin=ORIGIN, release="winch", firmware="ardupilot")
    out = tmp_path / "five.plan"
    out.write_text(qgc.to_plan_text(plan, options))
    imported = mavsdk_mission_raw.import_qgroundcontrol_mission(str(out))
    assert_items_equal(mi.mission_items(plan, options), imported.mission_items)
    assert json.loads(out.read_text())["mission"]["firmwareType"] == 3


def test_mavsdk_rejects_a_wrong_version(
    campus: Problem, mavsdk_mission_raw: Any, tmp_path: Path
) -> None:
    """The importer really checks: our version numbers are the ones it requires."""
    doc = qgc.to_plan_dict(campus_plan(campus), MissionOptions())
    doc["mission"]["version"] = 3
    bad = tmp_path / "bad.plan"
    bad.write_text(json.dumps(doc))
    with pytest.raises(Exception, match="PARSE"):
        mavsdk_mission_raw.import_qgroundcontrol_mission(str(bad))


def _plan_json(plan: Plan, tmp_path: Path) -> Path:
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan.to_dict()))
    return path


def _load_wpl(path: Path) -> list[Any]:
    from pymavlink import mavwp

    loader = mavwp.MAVWPLoader()
    loader.load(str(path))
    return [loader.wp(i) for i in range(loader.count())]


def test_wpl_round_trips_through_pymavlink(campus: Problem, tmp_path: Path) -> None:
    plan = campus_plan(campus)
    options = MissionOptions(home_alt_m=12.5, firmware="ardupilot")  # WPL is ArduPilot's
    out = tmp_path / "campus.waypoints"
    res = run_cli(
        "export",
        str(_plan_json(plan, tmp_path)),
        "--problem",
        str(EXAMPLES / "campus_deliveries.json"),
        "-f",
        "wpl",
        "-o",
        str(out),
        "--home-alt",
        "12.5",
    )
    assert res.code == 0
    assert out.read_text().startswith("QGC WPL 110\n")
    loaded = _load_wpl(out)
    home = loaded[0]
    assert home.seq == 0 and home.command == mi.MAV_CMD_NAV_WAYPOINT and home.frame == 0
    assert (round(home.x * 1e7), round(home.y * 1e7), home.z) == (
        round(campus.depot.lat * 1e7),
        round(campus.depot.lon * 1e7),
        12.5,
    )  # type: ignore[operator]
    assert_items_equal(mi.mission_items(plan, options), loaded[1:], seq_offset=1)


@settings(max_examples=15)
@given(problems(max_n=5), st.data())
def test_wpl_and_qgc_round_trip_random_plans(problem: Problem, data: st.DataObject) -> None:
    """Any judged plan, any order and speeds: pymavlink reads back exactly our items, and the
    .plan file holds the same items."""
    order, speeds = draw_order_and_speeds(data, problem)
    plan = uavplan.evaluate(problem, order, speeds)
    release = data.draw(st.sampled_from(["gripper", "winch", "servo", "none"]))
    options = MissionOptions(
        origin=ORIGIN,
        release=release,
        altitude_m=data.draw(st.sampled_from([10.0, 30.0, 120.5])),
        firmware="ardupilot",
    )
    if not plan.feasible:
        with pytest.raises(FormatError, match="infeasible"):
            mi.mission_items(plan, options)
        return
    if release != "none" and sum(s.payload_kg > 0 for s in plan.stops) > 1:
        with pytest.raises(FormatError, match="releases only once"):
            mi.mission_items(plan, options)
        return
    items = mi.mission_items(plan, options)
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "m.waypoints"
        path.write_text(wpl.to_wpl_text(plan, options))
        assert_items_equal(items, _load_wpl(path)[1:], seq_offset=1)
    if not order:
        return
    doc = qgc.to_plan_dict(plan, options)
    contents = qgc.read_plan(doc)
    assert [w.seq for w in contents.waypoints] == [
        it.seq + 1 for it in items if it.command == mi.MAV_CMD_NAV_WAYPOINT
    ][:-1]  # the last NAV_WAYPOINT is the depot, before the landing


def test_mavlink_export_json(
    campus: Problem, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = campus_plan(campus)
    args = [
        "export",
        str(_plan_json(plan, tmp_path)),
        "--problem",
        str(EXAMPLES / "campus_deliveries.json"),
        "-f",
        "mavlink",
    ]
    # the list differs by firmware: without --firmware it is refused
    assert main(args) == 2
    assert "--firmware: -f mavlink needs px4 or ardupilot" in capsys.readouterr().err
    res = run_cli(*args, "--firmware", "px4")
    assert res.code == 0
    doc = res.json()
    assert doc["firmware"] == "px4" and doc["autopilot"] == 12 and doc["home_item"] is False
    ours = mi.mission_items(plan, MissionOptions(firmware="px4"))
    assert len(doc["items"]) == len(ours)
    fields = {
        "seq",
        "frame",
        "command",
        "current",
        "autocontinue",
        "param1",
        "param2",
        "param3",
        "param4",
        "x",
        "y",
        "z",
        "mission_type",
    }
    for d, it in zip(doc["items"], ours, strict=True):
        assert set(d) == fields
        assert d["command"] == it.command and d["x"] == it.x and isinstance(d["x"], int)
        assert d["param4"] is None if math.isnan(it.param4) else d["param4"] == it.param4
    assert doc["items"][0]["command"] == 22  # PX4: the take-off first, no home
    # ArduPilot: home first, at seq 0
    res = run_cli(*args, "--firmware", "ardupilot")
    assert res.code == 0
    ardu = res.json()
    assert ardu["firmware"] == "ardupilot" and ardu["home_item"] is True
    items = ardu["items"]
    assert len(items) == len(ours) + 1
    assert items[0]["frame"] == 0 and items[0]["command"] == 16 and items[1]["command"] == 22
    assert [d["seq"] for d in items] == list(range(len(items)))
    # the mission reader used by the flight model takes either form back
    from uavplan.flight.missions import read_mission

    for name, text in (("px4.json", json.dumps(doc)), ("ap.json", json.dumps(ardu))):
        (tmp_path / name).write_text(text)
        m = read_mission(tmp_path / name)
        assert m.has_home_item == (name == "ap.json")
        assert m.home == pytest.approx((campus.depot.lat, campus.depot.lon))


def test_wpl_is_ardupilot_only(campus: Problem, tmp_path: Path) -> None:
    plan = campus_plan(campus)
    with pytest.raises(FormatError, match="WPL file is ArduPilot's"):
        wpl.to_wpl_text(plan, MissionOptions(firmware="px4"))
    text = wpl.to_wpl_text(plan, MissionOptions(firmware=None))
    assert text.splitlines()[1].split("\t")[3] == "16"  # home at seq 0


@pytest.mark.parametrize(
    ("example", "golden", "extra"),
    [
        ("campus_deliveries.json", "campus_deliveries.plan", []),
        ("five_stops_local.json", "five_stops_local.plan", ["--origin", "52.2,0.12"]),
    ],
)
def test_qgc_golden_files(example: str, golden: str, extra: list[str], tmp_path: Path) -> None:
    """The exports of the shipped examples' optimal plans (found by the exact solver and
    stored as order + speeds in tests/data/golden/*.plan.json) match the golden files
    (floats to 6 decimals)."""
    problem = EXAMPLES / example
    plan_json = DATA / "golden" / example.replace(".json", ".plan.json")
    out = tmp_path / golden
    assert main(["export", str(plan_json), "--problem", str(problem), "-o", str(out), *extra]) == 0
    expected = json.loads((DATA / "golden" / golden).read_text())
    assert rounded(json.loads(out.read_text())) == rounded(expected)


def test_local_frame_without_origin_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "x.plan"
    for fmt in ("qgc", "wpl", "mavlink", "geojson"):
        res = run_cli(
            "export",
            str(EXAMPLES / "five_stops_local.json"),
            "-f",
            fmt,
            "-o",
            str(out),
            *(["--firmware", "px4"] if fmt == "mavlink" else []),
        )
        assert res.code == 2
        err = res.err
        assert err.count("\n") == 1 and "--origin LAT,LON" in err and "Traceback" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--release", "rope"], "--release: unknown 'rope'"),
        (["--firmware", "inav"], "--firmware: unknown"),
        (["--altitude", "-5"], "--altitude"),
        (["--origin", "north"], "--origin"),
        (["-f", "kml"], "--format: unknown 'kml'"),
        (["-f", "png"], "-o"),
        (["-f", "wpl", "--firmware", "px4"], "WPL file is ArduPilot's"),
        (["-f", "mavlink"], "--firmware: -f mavlink needs"),
    ],
)
def test_bad_export_options(args: list[str], message: str) -> None:
    res = run_cli("export", str(EXAMPLES / "campus_deliveries.json"), *args)
    assert res.code == 2
    err = res.err
    assert message in err and err.count("\n") == 1


def test_plan_json_must_match_its_problem(
    campus: Problem, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan_json = _plan_json(campus_plan(campus), tmp_path)
    res = run_cli("export", str(plan_json))
    assert res.code == 2
    assert "--problem" in res.err
    assert (
        main(["export", str(plan_json), "--problem", str(EXAMPLES / "five_stops_local.json")]) == 2
    )
    assert "the plan is for 'campus-deliveries'" in capsys.readouterr().err
    doc = json.loads(plan_json.read_text())
    doc["energy_wh"] += 1.0
    plan_json.write_text(json.dumps(doc))
    assert (
        main(["export", str(plan_json), "--problem", str(EXAMPLES / "campus_deliveries.json")]) == 2
    )
    assert "energy_wh" in capsys.readouterr().err


def test_export_reads_the_evaluated_plan(campus: Problem, tmp_path: Path) -> None:
    """The plan rebuilt from plan JSON is the evaluator's plan, leg for leg."""
    from uavplan.formats.planfile import load_plan_json

    plan = campus_plan(campus)
    again = load_plan_json(_plan_json(plan, tmp_path), campus)
    assert again.legs == plan.legs and again.stops == plan.stops


def test_unwritable_output_is_one_line(campus: Problem, tmp_path: Path) -> None:
    out = tmp_path / "missing-dir" / "x.plan"
    res = run_cli("export", str(EXAMPLES / "campus_deliveries.json"), "-o", str(out))
    assert res.code == 2
    assert "cannot write" in res.err
    with pytest.raises(FormatError):
        qgc.read_plan({"fileType": "Plan"})


@pytest.mark.parametrize("example", ["campus_deliveries", "five_stops_local"])
def test_stored_golden_plans_are_still_optimal(example: str) -> None:
    """The stored plans are what the exact solver finds (same misses and energy)."""
    problem = uavplan.load_problem(EXAMPLES / f"{example}.json")
    doc = json.loads((DATA / "golden" / f"{example}.plan.json").read_text())
    stored = uavplan.evaluate(problem, doc["order"], doc["speeds_ms"])
    best = uavplan.solve(problem, "exact", time_limit_s=60.0)
    assert best.optimal
    assert stored.missed == best.missed and len(stored.skipped) == len(best.skipped)
    assert stored.energy_wh == pytest.approx(best.energy_wh, rel=1e-9)


def test_no_mission_for_an_infeasible_plan(tmp_path: Path) -> None:
    # the campus example flown at 3 m/s everywhere breaks the energy budget
    problem = uavplan.load_problem(EXAMPLES / "campus_deliveries.json")
    slow = uavplan.evaluate(problem, [w.id for w in problem.waypoints], [3.0] * (problem.n + 1))
    assert not slow.feasible
    plan_json = tmp_path / "slow.json"
    plan_json.write_text(json.dumps(slow.to_dict()))
    for fmt in ("qgc", "wpl", "mavlink"):
        out = tmp_path / f"out.{fmt}"
        args = ["export", str(plan_json), "--problem", str(EXAMPLES / "campus_deliveries.json")]
        assert main([*args, "-f", fmt, "-o", str(out)]) == 2
        assert not out.exists()
    # a picture of it is still allowed: it shows why
    assert main([*args, "-f", "geojson", "-o", str(tmp_path / "slow.geojson")]) == 0
