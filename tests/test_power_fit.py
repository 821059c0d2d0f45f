"""The simulation-plus-measurement pipeline: traces -> piecewise-linear fit -> profile."""

from __future__ import annotations

import csv
import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from tests.helpers import run_cli
from uavplan import power
from uavplan.cli import main
from uavplan.power.fit import (
    Traces,
    fit_thrust_fraction,
    read_current_curve,
    read_traces,
    sha256_bytes,
)

DATA = Path(str(resources.files("uavplan.power") / "data"))
PROFILES = Path(str(resources.files("uavplan.power") / "profiles"))
CURVE = DATA / "crazyflie2_thrust_current_bitcraze2015.csv"


@pytest.mark.parametrize(
    ("profile", "traces", "vehicle"),
    [
        ("paper-1kg", "traces-quad-1kg.csv", "vehicle-paper-1kg.json"),
        ("crazyflie21", "traces-crazyflie.csv", "vehicle-crazyflie21.json"),
    ],
)
def test_shipped_profiles_regenerate_bit_for_bit(
    profile: str, traces: str, vehicle: str, tmp_path: Path
) -> None:
    out = tmp_path / f"{profile}.json"
    args = ["power", "fit", "--traces", str(DATA / traces), "--current-curve", str(CURVE)]
    assert main([*args, "--vehicle", str(DATA / vehicle), "-o", str(out)]) == 0
    assert out.read_bytes() == (PROFILES / f"{profile}.json").read_bytes()
    cal = json.loads(out.read_text())["calibration"]
    assert cal["traces"]["sha256"] == sha256_bytes((DATA / traces).read_bytes())
    assert cal["current_curve"]["sha256"] == sha256_bytes(CURVE.read_bytes())


def test_paper_1kg_power_by_hand() -> None:
    # 1.5 kg at 6 m/s: thrust fraction from the shipped coefficients, then the Bitcraze
    # curve interpolated by hand, times 3.7 V.
    tf = json.loads((PROFILES / "paper-1kg.json").read_text())["power_model"]["thrust_fraction"]
    m, v = 1.5, 6.0
    f = tf["intercept"] + tf["mass_coef"] * m + tf["speed_coef"] * v
    f += tf["mass_speed_coef"] * m * v
    f += sum(c * max(0.0, v - k) for k, c in tf["speed_knots"])
    f += sum(c * max(0.0, m - k) for k, c in tf["mass_knots"])
    assert 0.55 < f < 0.58  # 1.5 kg on 26 N: weight alone is 14.7 / 26 = 0.566
    rows = list(csv.DictReader(CURVE.read_text().splitlines()))
    g = [float(r["thrust_g"]) / 57.9 for r in rows]
    a = [float(r["current_a"]) for r in rows]
    i = next(k for k in range(len(g) - 1) if g[k] <= f <= g[k + 1])
    current = a[i] + (a[i + 1] - a[i]) * (f - g[i]) / (g[i + 1] - g[i])
    assert power.load("paper-1kg").power_w(m, v) == pytest.approx(3.7 * current, rel=1e-9)


def test_fit_matches_the_traces_and_the_physics() -> None:
    tr = read_traces(DATA / "traces-quad-1kg.csv")
    fit = fit_thrust_fraction(tr)
    pred = fit.predict(tr.mass_kg, tr.speed_ms)
    assert np.max(np.abs(pred - tr.thrust_fraction)) < 0.002
    assert fit.heldout_mape_percent < 0.5
    # in the simulation, thrust covers weight and drag: at 3 m/s nearly m g / 26 N
    slow = tr.speed_ms == 3.0
    assert np.allclose(tr.thrust_fraction[slow], tr.mass_kg[slow] * 9.81 / 26.0, rtol=0.01)


def test_fit_recovers_a_known_piecewise_linear_function() -> None:
    m, v = np.meshgrid(np.arange(1.0, 2.01, 0.25), np.arange(3.0, 8.01, 0.5), indexing="ij")
    m, v = m.ravel(), v.ravel()
    f = 0.02 + 0.35 * m + 0.004 * v + 0.001 * m * v + 0.01 * np.maximum(v - 6.0, 0.0)
    fit = fit_thrust_fraction(Traces(m, v, f, sha256="x", name="synthetic"))
    assert [k for k, _ in fit.speed_knots] == [6.0]
    assert fit.mass_knots == ()
    assert fit.intercept == pytest.approx(0.02, abs=1e-8)
    assert fit.mass_coef == pytest.approx(0.35, abs=1e-8)
    assert fit.speed_knots[0][1] == pytest.approx(0.01, abs=1e-8)
    assert fit.rmse < 1e-8 and fit.heldout_mape_percent < 1e-6


def test_current_curve_is_the_bitcraze_table_over_its_largest_thrust() -> None:
    c = read_current_curve(CURVE)
    assert c.max_thrust_g == 57.9
    assert c.thrust_fraction[0] == 0.0 and c.thrust_fraction[-1] == 1.0
    assert c.current_a[0] == 0.24 and c.current_a[-1] == 4.44
    assert len(c.thrust_fraction) == 16


def test_shipped_data_cites_its_source() -> None:
    readme = (DATA / "README.md").read_text()
    assert "Bitcraze" in readme and "crazyflie2_thrust_current_bitcraze2015.csv" in readme
    assert "uavplan power simulate" in readme


def test_bad_traces_exit_2_and_write_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "t.csv"
    bad.write_text("mass_kg,speed_ms\n1,3\n")
    out = tmp_path / "p.json"
    code = main(
        ["power", "fit", "--traces", str(bad), "--current-curve", str(CURVE), "-o", str(out)]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --traces:") and "thrust_fraction" in err
    assert err.count("\n") == 1
    assert not out.exists() and not list(tmp_path.glob("*.tmp"))


def test_bad_current_curve_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "c.csv"
    bad.write_text("thrust_g,current_a\n0,1\n10,0.5\n")
    out = tmp_path / "p.json"
    code = main(
        [
            "power",
            "fit",
            "--traces",
            str(DATA / "traces-crazyflie.csv"),
            "--current-curve",
            str(bad),
            "-o",
            str(out),
        ]
    )
    assert code == 2
    assert "current must not fall" in capsys.readouterr().err
    assert not out.exists()


def test_show_unknown_profile_exits_2() -> None:
    res = run_cli("power", "show", "no-such-drone")
    assert res.code == 2
    assert "unknown profile" in res.err


def test_simulate_a_tiny_grid_matches_the_shipped_traces(tmp_path: Path) -> None:
    pytest.importorskip("rotorpy", reason="RotorPy not installed: pip install 'uavplan[sim]'")
    out = tmp_path / "t.csv"
    res = run_cli(
        "power",
        "simulate",
        "--vehicle",
        "crazyflie",
        "--speeds",
        "3,8",
        "--payloads",
        "0.01",
        "-o",
        str(out),
    )
    assert res.code == 0
    new = list(csv.DictReader(out.read_text().splitlines()))
    old = {
        (r["payload_kg"], r["speed_ms"]): r
        for r in csv.DictReader((DATA / "traces-crazyflie.csv").read_text().splitlines())
    }
    assert len(new) == 2
    for r in new:
        ref = old[(r["payload_kg"], r["speed_ms"])]
        assert float(r["thrust_fraction"]) == pytest.approx(float(ref["thrust_fraction"]), rel=1e-6)


def test_simulate_rejects_bad_ranges(tmp_path: Path) -> None:
    out = tmp_path / "t.csv"
    res = run_cli("power", "simulate", "--speeds", "8:3:1", "-o", str(out))
    assert res.code == 2
    assert "--speeds" in res.err
    assert main(["power", "simulate", "--vehicle", "x", "-o", str(out)]) == 2
    assert not out.exists()


def test_parse_range_accepts_numbers_and_ranges() -> None:
    from uavplan.power.simulate import parse_range

    assert parse_range("0,3:5:0.5", "--speeds") == [0.0, 3.0, 3.5, 4.0, 4.5, 5.0]
    assert parse_range("0:0.015:0.005", "--payloads") == [0.0, 0.005, 0.01, 0.015]
    assert parse_range("8,3,3", "--speeds") == [3.0, 8.0]
    for bad in ("", "a", "3:1:1", "1:2:0", "1:2"):
        with pytest.raises(ValueError, match="--speeds"):
            parse_range(bad, "--speeds")


def test_missing_optional_packages_name_their_extra(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "rotorpy", None)
    out = tmp_path / "t.csv"
    res = run_cli("power", "simulate", "--speeds", "3", "--payloads", "0", "-o", str(out))
    assert res.code == 2
    assert "uavplan[sim]" in res.err
    assert not out.exists()
    monkeypatch.setitem(sys.modules, "pyulog", None)
    log = tmp_path / "a.ulg"
    log.write_bytes(b"ULog")
    args = ["power", "fit-logs", str(log), "--payload-kg", "0", "--empty-mass-kg", "1"]
    res = run_cli(*args, "--battery-wh", "5", "-o", str(tmp_path / "p.json"))
    assert res.code == 2
    assert "uavplan[fit]" in res.err
