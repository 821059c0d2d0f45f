"""Missions, traces and their events; the fit and check commands; log readers."""

from __future__ import annotations

import gzip
import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest

from tests.helpers import DATA, EXAMPLES, run_cli, ulog_bytes
from uavplan.cli import main
from uavplan.flight.fit import firmware_of, fit, load_flight, load_params
from uavplan.flight.missions import MissionReadError, nav_steps, read_mission
from uavplan.flight.traces import TraceReadError, flown_events, read_trace
from uavplan.geo import radii_of_curvature_m

SITL = DATA / "sitl"


def test_wpl_mission_has_home_and_speeds_apply_to_the_next_leg() -> None:
    m = read_mission(SITL / "mixed_speeds.waypoints")
    assert m.has_home_item and m.home == (52.19414, 0.1375)
    steps = nav_steps(m)
    assert [s.kind for s in steps] == ["takeoff", *["waypoint"] * 4, "rtl"]
    # DO_CHANGE_SPEED 8, 3, 8, 5 before the four waypoints
    assert [s.speed_ms for s in steps[1:5]] == [8.0, 3.0, 8.0, 5.0]
    assert steps[4].hold_s == 5.0
    north = math.radians(52.20132652 - 52.19414) * radii_of_curvature_m(52.198)[0]
    assert steps[1].y_m == pytest.approx(north, rel=1e-4)
    assert not steps[5].speed_just_before  # a waypoint, not a speed change, precedes RTL


def test_mavlink_list_without_home_takes_home_from_the_takeoff() -> None:
    m = read_mission(SITL / "px4" / "delivery_campus.mavlink.json")
    assert not m.has_home_item
    assert m.home == pytest.approx((52.19826, 0.12056))
    assert firmware_of(m, {}) == "px4"
    assert firmware_of(read_mission(SITL / "holds.waypoints"), {}) == "ardupilot"
    assert firmware_of(m, {"WPNAV_SPEED": 1000}) == "ardupilot"


def test_flown_departures_match_the_summaries() -> None:
    # the SITL summary lists when MISSION_CURRENT moved past each waypoint
    summary = json.loads((SITL / "stops_5ms.json").read_text())
    m = read_mission(SITL / "stops_5ms.waypoints")
    steps = nav_steps(m)
    ev = flown_events(read_trace(SITL / "stops_5ms.csv.gz"), m, steps, 2.0)
    got = [e.depart_s for e in ev.steps]
    want = [w["t_s"] for w in summary["waypoints"]]
    assert got == pytest.approx(want, abs=0.25)
    assert ev.landed_s == pytest.approx(summary["landed_s"], abs=0.25)
    # arrivals within 2 m, 2.6 s before the 5 s hold ends... plus the hold
    assert all(7.0 < e.depart_s - e.arrive_s < 8.2 for e in ev.steps)


def test_px4_arrivals_match_the_summary() -> None:
    summary = json.loads((SITL / "px4" / "delivery_campus.json").read_text())
    f = load_flight(SITL / "px4" / "delivery_campus.csv.gz")
    assert f.firmware == "px4"
    got = [e.arrive_s for e in f.flown.steps]
    assert got == pytest.approx([w["arrive_s"] for w in summary["waypoints"]], abs=0.3)
    assert f.flown.home_s == pytest.approx(summary["rtl"]["home_reached_s"], abs=0.3)


def test_bad_files_give_one_line_errors(tmp_path: Path) -> None:
    bad = tmp_path / "x.csv"
    bad.write_text("t_s,lat\n1,2\n")
    with pytest.raises(TraceReadError, match="missing column 'lon'"):
        read_trace(bad)
    with pytest.raises(TraceReadError, match="unknown trace type"):
        read_trace(SITL / "holds.json")
    w = tmp_path / "m.waypoints"
    w.write_text("QGC WPL 110\n0\t1\t0\t16\n")
    with pytest.raises(MissionReadError, match="line 2"):
        read_mission(w)
    lone = tmp_path / "lone.csv.gz"
    lone.write_bytes((SITL / "holds.csv.gz").read_bytes())
    assert main(["flight", "fit", str(lone), "-o", str(tmp_path / "o.json")]) == 2
    assert not (tmp_path / "o.json").exists()


def test_fit_on_stop_flights_is_tight_and_has_no_corner_terms() -> None:
    flights = [load_flight(SITL / f"{n}.csv.gz") for n in ("stops_3ms", "stops_8ms", "holds")]
    base = fit(flights)
    assert 0.2 < base.fitted["start_delay_s"] < 1.0
    assert base.rms_s < 0.5
    assert "corner_jerk_ms3" not in base.fitted  # no corners in these flights


def test_fit_command_writes_parameters_that_load(tmp_path: Path) -> None:
    out = tmp_path / "ap.json"
    traces = [str(SITL / f"{n}.csv.gz") for n in ("stops_5ms", "sharp_corners", "holds")]
    assert main(["flight", "fit", *traces, "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["firmware"] == "ardupilot"
    assert doc["firmware_params"]["WPNAV_ACCEL"] == 250.0
    assert set(doc["fit"]["per_flight"]) == {"stops_5ms", "sharp_corners", "holds"}
    fp = load_params(out)
    assert fp.values["corner_accel_m2s2"] == pytest.approx(doc["fitted"]["corner_accel_m2s2"])
    assert 2.0 < fp.values["corner_accel_m2s2"] < 5.0  # measured from the corner speeds


def test_check_command_reports_the_missed_deadline(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        [
            "flight",
            "check",
            str(SITL / "delivery_campus.plan.json"),
            "--problem",
            str(EXAMPLES / "campus_deliveries.json"),
            "--trace",
            str(SITL / "delivery_campus.csv.gz"),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0
    # parkers-piece: planned 836 s against a 900 s deadline, flown 901 s
    line = next(x for x in out.splitlines() if x.startswith("parkers-piece"))
    assert "MISSED (plan: met)" in line
    assert "deadlines met: plan 6, flight 5 of 8" in out


def test_check_refuses_parameters_of_the_other_firmware(tmp_path: Path) -> None:
    px4_fit = Path(__file__).parent.parent / "src" / "uavplan" / "flight" / "data" / "px4.json"
    code = main(
        [
            "flight",
            "check",
            str(SITL / "delivery_campus.plan.json"),
            "--problem",
            str(EXAMPLES / "campus_deliveries.json"),
            "--trace",
            str(SITL / "delivery_campus.csv.gz"),
            "--flight-params",
            str(px4_fit),
        ]
    )
    assert code == 2


# --- logs built byte by byte: PX4 ULog and ArduPilot DataFlash ------------------------


def _csv_columns(path: Path) -> dict[str, np.ndarray]:
    with gzip.open(path, "rt") as fh:
        head = fh.readline().strip().split(",")
        rows = [line.strip().split(",") for line in fh]
    cols = {}
    for i, h in enumerate(head):
        vals = [r[i] for r in rows]
        cols[h] = np.array([float(v) if v else np.nan for v in vals])
    return cols


def test_ulog_trace_gives_the_same_events_as_the_csv(tmp_path: Path) -> None:
    pytest.importorskip("pyulog")
    src = SITL / "px4" / "delivery_campus.csv.gz"
    c = _csv_columns(src)
    boot = 100.0  # the log clock starts before lift-off
    us = ((c["t_s"] + boot) * 1e6).astype(np.int64)
    seq = np.where(c["mission_seq"] < 0, 0, c["mission_seq"])
    topics = [
        (
            "vehicle_global_position",
            [("uint64_t", "timestamp"), ("double", "lat"), ("double", "lon")],
            [(int(u), float(a), float(b)) for u, a, b in zip(us, c["lat"], c["lon"], strict=True)],
        ),
        (
            "vehicle_local_position",
            [("uint64_t", "timestamp"), ("float", "z")],
            [(int(u) + 1, -float(h)) for u, h in zip(us, c["rel_alt_m"], strict=True)],
        ),
        (
            "mission_result",
            [("uint64_t", "timestamp"), ("uint16_t", "seq_current")],
            [(int(u) + 2, int(s)) for u, s in zip(us, seq, strict=True)],
        ),
    ]
    log = tmp_path / "delivery_campus.ulg"
    log.write_bytes(ulog_bytes(topics))
    for side in ("mavlink.json", "json"):
        (tmp_path / f"delivery_campus.{side}").write_bytes(
            (SITL / "px4" / f"delivery_campus.{side}").read_bytes()
        )
    from_log = load_flight(log)
    from_csv = load_flight(src)
    a = [e.arrive_s for e in from_log.flown.steps]
    b = [e.arrive_s for e in from_csv.flown.steps]
    assert a == pytest.approx(b, abs=0.25)
    assert from_log.flown.takeoff_s == pytest.approx(from_csv.flown.takeoff_s, abs=0.25)


def _df_message(kind: int, fmt: str, *values: object) -> bytes:
    return bytes([0xA3, 0x95, kind]) + struct.pack("<" + fmt, *values)


def _df_fmt(kind: int, name: str, fmt: str, columns: str) -> bytes:
    length = 3 + struct.calcsize(
        "<" + fmt.replace("L", "i").replace("Z", "64s").replace("N", "16s")
    )
    return _df_message(
        0x80,
        "BB4s16s64s",
        kind,
        length,
        name.encode(),
        fmt.encode(),
        columns.encode(),
    )


def test_dataflash_trace_gives_the_same_events_as_the_csv(tmp_path: Path) -> None:
    pytest.importorskip("pymavlink")
    src = SITL / "stops_8ms.csv.gz"
    c = _csv_columns(src)
    out = bytearray()
    out += _df_fmt(0x81, "POS", "QLLfff", "TimeUS,Lat,Lng,Alt,RelHomeAlt,RelOriginAlt")
    out += _df_fmt(0x82, "MSG", "QZ", "TimeUS,Message")
    out += _df_fmt(0x83, "PARM", "QNf", "TimeUS,Name,Value")
    for name, value in (("WPNAV_ACCEL", 250.0), ("WPNAV_SPEED", 1000.0), ("WPNAV_RADIUS", 200.0)):
        out += _df_message(0x83, "Q16sf", 1, name.encode(), value)
    boot = 50.0
    last = None
    for t, la, lo, h, s in zip(
        c["t_s"], c["lat"], c["lon"], c["rel_alt_m"], c["mission_seq"], strict=True
    ):
        us = int((t + boot) * 1e6)
        if s != last and s >= 0:
            out += _df_message(0x82, "Q64s", us, f"Mission: {int(s)} WP".encode())
            last = s
        out += _df_message(0x81, "Qiifff", us, round(la * 1e7), round(lo * 1e7), 10.0 + h, h, h)
    log = tmp_path / "stops_8ms.bin"
    log.write_bytes(bytes(out))
    (tmp_path / "stops_8ms.waypoints").write_bytes((SITL / "stops_8ms.waypoints").read_bytes())
    from_log = load_flight(log)  # parameters from the log's PARM messages
    assert from_log.firmware == "ardupilot"
    assert from_log.firmware_params["WPNAV_ACCEL"] == 250.0
    from_csv = load_flight(src)
    a = [e.arrive_s for e in from_log.flown.steps]
    b = [e.arrive_s for e in from_csv.flown.steps]
    assert a == pytest.approx(b, abs=0.25)
    assert [e.depart_s for e in from_log.flown.steps] == pytest.approx(
        [e.depart_s for e in from_csv.flown.steps], abs=0.25
    )


def test_show_command_prints_the_model_and_its_sources() -> None:
    res = run_cli("flight", "show", "ardupilot")
    assert res.code == 0
    out = res.out
    assert "flight model: ardupilot" in out
    line = next(x for x in out.splitlines() if x.strip().startswith("WPNAV_JERK"))
    assert "ardupilot.org" in line
    assert "accel_ms2" in out and "2.5" in out
    assert main(["flight", "show", "missing.json"]) == 2
