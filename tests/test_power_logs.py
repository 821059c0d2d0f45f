"""Fitting P(mass, speed) from flight logs: synthetic PX4 ULog files and CMU-layout CSV.

The logs are generated here from a known model, with noise and take-off, climb, turn and
landing phases around the cruise legs; the fit must find the cruise segments and recover
the model within the tolerances stated in each test.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from tests.helpers import run_cli, ulog_bytes
from uavplan import power
from uavplan.cli import main
from uavplan.power.logs import find_segments, fit_segments, read_cmu_csv

EMPTY_KG = 3.68  # a DJI Matrice 100 of the CMU data set, roughly


def true_power_w(m: float | np.ndarray, v: float | np.ndarray) -> np.ndarray:
    """The known model the logs are generated from (W): poly form, rising with mass."""
    m = np.asarray(m, float)
    v = np.asarray(v, float)
    return np.asarray((150 - 4.0 * v - 0.9 * v**2 + 0.09 * v**3) + m * (95 - 2.0 * v + 0.35 * v**2))


def flight(
    payload_kg: float, speeds: list[float], rng: np.random.Generator, dt: float = 0.1
) -> dict[str, np.ndarray]:
    """One synthetic flight: take-off climb, level legs at each speed (with accelerations
    between them), a descent; noisy voltage and current whose product follows the model."""
    t_parts, v_parts, vz_parts = [], [], []
    t0 = 0.0

    def add(duration: float, v_from: float, v_to: float, vz: float) -> None:
        nonlocal t0
        n = round(duration / dt)
        t_parts.append(t0 + dt * np.arange(n))
        v_parts.append(np.linspace(v_from, v_to, n))
        vz_parts.append(np.full(n, vz))
        t0 += n * dt

    add(8.0, 0.0, 0.0, -2.5)  # climb (NED: negative is up)
    add(10.0, 0.0, 0.0, 0.0)  # hover
    prev = 0.0
    for s in speeds:
        add(3.0, prev, s, 0.0)  # accelerate
        add(20.0, s, s, 0.0)  # cruise
        prev = s
    add(4.0, prev, 0.0, 0.0)
    add(8.0, 0.0, 0.0, 2.0)  # descend
    t = np.concatenate(t_parts)
    v = np.concatenate(v_parts)
    vz = np.concatenate(vz_parts)
    speed = v + rng.normal(0, 0.05, v.size)
    p = true_power_w(EMPTY_KG + payload_kg, np.abs(v)) + np.where(vz < 0, 120.0, 0.0)
    p = p * (1 + rng.normal(0, 0.01, v.size))
    volt = 22.8 - 0.00005 * t + rng.normal(0, 0.02, v.size)
    return {
        "t": t,
        "vx": speed * 0.8,
        "vy": speed * 0.6,
        "vz": vz + rng.normal(0, 0.03, v.size),
        "volt": volt,
        "current": p / volt,
    }


SPEEDS = [[2.0, 4.0, 6.0, 8.0, 10.0, 12.0], [3.0, 5.0, 7.0, 9.0, 11.0]]
PAYLOADS_KG = [0.0, 0.25, 0.5]


def write_cmu_csv(path: Path, rng: np.random.Generator) -> None:
    """The CMU Matrice 100 column layout (payload in grams), several flights."""
    cols = [
        "time",
        "wind_speed",
        "wind_angle",
        "battery_voltage",
        "battery_current",
        "position_x",
        "position_y",
        "position_z",
        "orientation_x",
        "velocity_x",
        "velocity_y",
        "velocity_z",
        "angular_x",
        "linear_acceleration_x",
        "speed",
        "payload",
        "altitude",
        "date",
        "time_day",
        "flight",
        "route",
    ]
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, cols)
        w.writeheader()
        fid = 0
        for pay in PAYLOADS_KG:
            for speeds in SPEEDS:
                fid += 1
                f = flight(pay, speeds, rng)
                for i in range(f["t"].size):
                    w.writerow(
                        {
                            "time": f"{f['t'][i]:.2f}",
                            "wind_speed": "0.5",
                            "wind_angle": "10",
                            "battery_voltage": f"{f['volt'][i]:.4f}",
                            "battery_current": f"{f['current'][i]:.4f}",
                            "position_x": "0",
                            "position_y": "0",
                            "position_z": "0",
                            "orientation_x": "0",
                            "velocity_x": f"{f['vx'][i]:.4f}",
                            "velocity_y": f"{f['vy'][i]:.4f}",
                            "velocity_z": f"{f['vz'][i]:.4f}",
                            "angular_x": "0",
                            "linear_acceleration_x": "0",
                            "speed": "8",
                            "payload": f"{pay * 1000:g}",
                            "altitude": "50",
                            "date": "2019-04-07",
                            "time_day": "10:00",
                            "flight": str(fid),
                            "route": "R1",
                        }
                    )


def test_cmu_csv_fit_recovers_the_model(tmp_path: Path) -> None:
    path = tmp_path / "flights.csv"
    write_cmu_csv(path, np.random.default_rng(1))
    segs = read_cmu_csv(path, EMPTY_KG)
    # 6 flights: a hover and every cruise leg each (the climb and descent are not level)
    assert len(segs) == 3 * (1 + 6) + 3 * (1 + 5)
    fit = fit_segments(segs)
    m, v = np.meshgrid(EMPTY_KG + np.array(PAYLOADS_KG), np.arange(0.0, 12.01, 0.5))
    err = np.abs(fit.predict(m.ravel(), v.ravel()) - true_power_w(m.ravel(), v.ravel()))
    # stated tolerance: within 2 % of the true power anywhere in the logged range
    assert np.max(err / true_power_w(m.ravel(), v.ravel())) < 0.02
    assert fit.heldout_mape_percent < 2.0


def test_fit_logs_command_on_cmu_csv(tmp_path: Path) -> None:
    path = tmp_path / "flights.csv"
    write_cmu_csv(path, np.random.default_rng(2))
    out = tmp_path / "m100.json"
    res = run_cli(
        "power",
        "fit-logs",
        str(path),
        "--empty-mass-kg",
        str(EMPTY_KG),
        "--battery-wh",
        "130",
        "--name",
        "m100",
        "-o",
        str(out),
    )
    assert res.code == 0
    prof = power.load_profile(str(out))
    assert prof.raw["power_model"]["type"] == "poly"
    assert prof.max_takeoff_mass_kg == pytest.approx(EMPTY_KG + 0.5)
    assert float(prof.power.power_w(EMPTY_KG + 0.25, 8.0)) == pytest.approx(
        float(true_power_w(EMPTY_KG + 0.25, 8.0)), rel=0.02
    )
    assert prof.raw["calibration"]["fit"]["heldout"]["mape_percent"] < 2.0
    assert main(["power", "show", str(out)]) == 0


def test_segments_need_steady_level_flight() -> None:
    t = np.arange(0, 40, 0.1)
    v = np.where(t < 15, 5.0, 9.0)
    vz = np.where((t > 28) & (t < 31), 1.5, 0.0)  # a climb splits the second leg
    segs = find_segments(t, v, vz, np.full(t.size, 100.0), mass_kg=1.0, source="x")
    assert [round(s.speed_ms) for s in segs] == [5, 9, 9]
    assert segs[0].duration_s == pytest.approx(14.5, abs=0.6)
    assert all(s.power_w == 100.0 for s in segs)


# --- PX4 ULog, built byte by byte from the format specification -----------------------


def write_ulog(
    path: Path, payload_kg: float, speeds: list[float], rng: np.random.Generator
) -> None:
    f = flight(payload_kg, speeds, rng)
    us = (f["t"] * 1e6).astype(np.int64)
    bat = [
        (int(u) + 10, float(vv), float(c))
        for u, vv, c in zip(us, f["volt"], f["current"], strict=True)
    ]
    pos = [
        (int(u), float(a), float(b), float(c))
        for u, a, b, c in zip(us, f["vx"], f["vy"], f["vz"], strict=True)
    ]
    path.write_bytes(
        ulog_bytes(
            [
                (
                    "battery_status",
                    [("uint64_t", "timestamp"), ("float", "voltage_v"), ("float", "current_a")],
                    bat,
                ),
                (
                    "vehicle_local_position",
                    [("uint64_t", "timestamp"), ("float", "vx"), ("float", "vy"), ("float", "vz")],
                    pos,
                ),
            ]
        )
    )


def test_fit_logs_command_on_ulog_files(tmp_path: Path) -> None:
    pytest.importorskip("pyulog", reason="pyulog not installed: pip install 'uavplan[fit]'")
    rng = np.random.default_rng(3)
    paths = []
    for k, pay in enumerate(PAYLOADS_KG):
        for j, speeds in enumerate(SPEEDS):
            p = tmp_path / f"flight{k}{j}.ulg"
            write_ulog(p, pay, speeds, rng)
            paths.append(p)
    # payload of the last log from a sidecar, the others on the command line... all or none:
    out = tmp_path / "px4.json"
    args = ["power", "fit-logs", *map(str, paths)]
    for pay in PAYLOADS_KG:
        args += ["--payload-kg", str(pay), "--payload-kg", str(pay)]
    assert (
        main([*args, "--empty-mass-kg", str(EMPTY_KG), "--battery-wh", "130", "-o", str(out)]) == 0
    )
    prof = power.load_profile(str(out))
    for m in (EMPTY_KG, EMPTY_KG + 0.5):
        for v in (0.0, 4.0, 10.0):
            assert float(prof.power.power_w(m, v)) == pytest.approx(
                float(true_power_w(m, v)), rel=0.02
            )


def test_ulog_sidecar_payload_and_errors(tmp_path: Path) -> None:
    pytest.importorskip("pyulog", reason="pyulog not installed: pip install 'uavplan[fit]'")
    rng = np.random.default_rng(4)
    paths = []
    for k, pay in enumerate(PAYLOADS_KG):
        p = tmp_path / f"f{k}.ulg"
        write_ulog(p, pay, SPEEDS[0], rng)
        (tmp_path / f"f{k}.json").write_text(json.dumps({"payload_kg": pay}))
        paths.append(str(p))
    out = tmp_path / "o.json"
    res = run_cli(
        "power",
        "fit-logs",
        *paths,
        "--empty-mass-kg",
        "3.68",
        "--battery-wh",
        "100",
        "-o",
        str(out),
    )
    assert res.code == 0
    # a log that is not a ULog file
    bad = tmp_path / "bad.ulg"
    bad.write_bytes(b"not a log")
    out2 = tmp_path / "o2.json"
    res = run_cli(
        "power",
        "fit-logs",
        str(bad),
        "--payload-kg",
        "0",
        "--empty-mass-kg",
        "1",
        "--battery-wh",
        "10",
        "-o",
        str(out2),
    )
    assert res.code == 2
    err = res.err
    assert "bad.ulg" in err and err.count("\n") == 1
    assert not out2.exists()
    # no payload given and no sidecar
    (tmp_path / "f0.json").unlink()
    res = run_cli(
        "power", "fit-logs", paths[0], "--empty-mass-kg", "1", "--battery-wh", "10", "-o", str(out2)
    )
    assert res.code == 2
    assert "sidecar" in res.err


def test_fit_logs_needs_two_payloads(tmp_path: Path) -> None:
    path = tmp_path / "flights.csv"
    rng = np.random.default_rng(5)
    write_cmu_csv(path, rng)
    rows = list(csv.DictReader(path.read_text().splitlines()))
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, list(rows[0]))
        w.writeheader()
        w.writerows(r for r in rows if r["payload"] == "0")
    res = run_cli(
        "power",
        "fit-logs",
        str(path),
        "--empty-mass-kg",
        "3.68",
        "--battery-wh",
        "1",
        "-o",
        str(tmp_path / "x.json"),
    )
    assert res.code == 2
    assert "2 payloads" in res.err
