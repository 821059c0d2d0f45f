"""Flight model: S-curve kinematics, phase durations and energies, parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from uavplan.flight import (
    FlightParamsError,
    ardupilot,
    default_params,
    energy,
    params,
    phases,
    px4,
    vector,
)
from uavplan.flight.profile import (
    arrival_time_s,
    move_time_s,
    peak_speed_ms,
    ramp_distance_m,
    ramp_position_m,
    ramp_speed_ms,
    ramp_time_s,
    time_to_go_s,
)
from uavplan.power.profiles import load_profile

speeds = st.floats(0.2, 20.0)
accels = st.floats(0.5, 6.0)
jerks = st.floats(0.3, 10.0)
dists = st.floats(0.5, 3000.0)


def test_ramp_time_matches_the_textbook_cases() -> None:
    # v >= a^2/j: v/a + a/j; otherwise 2 sqrt(v/j) (Biagiotti & Melchiorri, sec. 3.4)
    assert ramp_time_s(8.0, 2.5, 1.0) == pytest.approx(8.0 / 2.5 + 2.5)
    assert ramp_time_s(4.0, 2.5, 1.0) == pytest.approx(2.0 * math.sqrt(4.0))
    # the two branches meet where v = a^2/j
    v = 2.5**2 / 1.0
    assert ramp_time_s(v * (1 - 1e-12), 2.5, 1.0) == pytest.approx(ramp_time_s(v, 2.5, 1.0))


@given(speeds, accels, jerks)
def test_ramp_ends_at_speed_and_covers_half_v_t(v: float, a: float, j: float) -> None:
    t = ramp_time_s(v, a, j)
    assert ramp_speed_ms(t, v, a, j) == pytest.approx(v, rel=1e-9)
    assert ramp_position_m(t, v, a, j) == pytest.approx(ramp_distance_m(v, a, j), rel=1e-9)
    assert ramp_distance_m(v, a, j) == pytest.approx(0.5 * v * t)


@given(speeds, accels, jerks, st.floats(0.01, 0.99))
def test_ramp_speed_is_the_derivative_of_position(v: float, a: float, j: float, f: float) -> None:
    t = ramp_time_s(v, a, j) * f
    h = 1e-6 * ramp_time_s(v, a, j)
    num = (ramp_position_m(t + h, v, a, j) - ramp_position_m(t - h, v, a, j)) / (2 * h)
    assert num == pytest.approx(ramp_speed_ms(t, v, a, j), rel=1e-4, abs=1e-6)
    # and it respects the limits: speed at most v, acceleration at most a
    dv = (ramp_speed_ms(t + h, v, a, j) - ramp_speed_ms(t - h, v, a, j)) / (2 * h)
    assert dv <= a * (1 + 1e-4)
    assert ramp_speed_ms(t, v, a, j) <= v * (1 + 1e-12)


@given(dists, speeds, accels, jerks)
def test_move_time_is_l_over_v_plus_ramp_or_a_short_leg(
    length: float, v: float, a: float, j: float
) -> None:
    t = move_time_s(length, v, a, j)
    assert t >= length / v - 1e-9
    vp = peak_speed_ms(length, v, a, j)
    assert vp <= v * (1 + 1e-12)
    if vp < v * (1 - 1e-9):
        # a short leg: the two ramps cover it exactly, no cruise
        assert 2 * ramp_distance_m(vp, a, j) == pytest.approx(length, rel=1e-9)
        assert t == pytest.approx(2 * ramp_time_s(vp, a, j), rel=1e-9)
    else:
        assert t == pytest.approx(length / v + ramp_time_s(v, a, j), rel=1e-9)
    # longer legs never take less time
    assert move_time_s(length * 1.1, v, a, j) >= t


@given(speeds, accels, jerks, st.floats(0.0, 1.0))
def test_time_to_go_inverts_the_braking_ramp(v: float, a: float, j: float, f: float) -> None:
    r = f * ramp_distance_m(v, a, j)
    s = time_to_go_s(r, v, a, j)
    assert ramp_position_m(s, v, a, j) == pytest.approx(r, rel=1e-7, abs=1e-9)


@given(dists, speeds, accels, jerks, st.floats(0.0, 5.0))
def test_arrival_inside_the_radius_comes_before_the_end(
    length: float, v: float, a: float, j: float, r: float
) -> None:
    t_arr = arrival_time_s(length, v, a, j, r)
    assert 0.0 <= t_arr <= move_time_s(length, v, a, j) + 1e-9


def test_stop_to_stop_leg_of_the_sitl_campus_flight() -> None:
    # ArduCopter defaults (2.5 m/s^2, 1 m/s^3, 2 m): a 721 m leg at 8 m/s arrives about
    # 3.8 s after l/v; the README of the SITL traces measured 3.7 s on average
    fp = default_params("ardupilot").packed()
    extra = phases.arrival_s(fp, 721.3, 8.0) - phases.effective_hold_s(fp, 0.0) - 721.3 / 8.0
    assert 3.0 < extra < 4.6


def test_hold_is_truncated_to_whole_seconds_only_on_ardupilot() -> None:
    ap = default_params("ardupilot").packed()
    p4 = default_params("px4").packed()
    assert phases.effective_hold_s(ap, 12.7) == 12.0
    assert phases.effective_hold_s(ap, 12.0) == 12.0
    assert phases.effective_hold_s(p4, 12.7) == pytest.approx(12.7)


def test_graded_climb_matches_numeric_integration() -> None:
    z = np.linspace(0.5, 30.0, 200001)
    v = np.interp(z, [5.0, 10.0], [1.5, 3.0])
    numeric = float(np.trapezoid(1.0 / v, z))
    closed = phases.graded_climb_s(0.5, 30.0, 5.0, 10.0, 1.5, 3.0)
    assert closed == pytest.approx(numeric, rel=1e-6)


def test_takeoff_and_landing_grow_with_altitude() -> None:
    for fw in ("ardupilot", "px4"):
        fp = default_params(fw).packed()
        t = [phases.takeoff_s(fp, h) for h in (10.0, 20.0, 30.0, 60.0)]
        d = [phases.landing_s(fp, h, 0.0) for h in (10.0, 20.0, 30.0, 60.0)]
        assert t == sorted(t) and d == sorted(d)
    ap = default_params("ardupilot").packed()
    # above LAND_ALT_LOW at WPNAV_SPEED_DN, below it at LAND_SPEED: 20/1.5 + 10/0.5
    assert phases.descent_s(ap, 30.0) == pytest.approx(20 / 1.5 + 10 / 0.5)


QUAD = load_profile("quad-1kg").power


@given(st.floats(1.0, 2.0), st.floats(1.0, 2000.0), st.floats(2.0, 12.0))
def test_leg_energy_integrates_power_over_the_profile(m: float, length: float, v: float) -> None:
    fp = default_params("ardupilot").packed()
    e = energy.leg_energy_j(fp, QUAD.kind, QUAD.params, m, length, v)
    # brute force: sample the speed profile finely and integrate P(m, v(t))
    a, j = fp[params.ACCEL], fp[params.JERK]
    vp = peak_speed_ms(length, v * fp[params.SPEED_RATIO], a, j)
    tr = ramp_time_s(vp, a, j)
    ts = np.linspace(0.0, tr, 4001)
    vs = np.array([ramp_speed_ms(t, vp, a, j) for t in ts])
    ramp = float(np.trapezoid(np.asarray(QUAD.power_w(np.full_like(vs, m), vs)), ts))
    cruise = (length - 2 * ramp_distance_m(vp, a, j)) / vp
    hover = float(QUAD.hover_power_w(m))
    # hover: the start delay, and settling before the hold (ArduCopter: after the move)
    still = fp[params.START_DELAY] + fp[params.SETTLE]
    expect = 2 * ramp + float(QUAD.power_w(m, vp)) * max(cruise, 0.0) + hover * still
    assert e == pytest.approx(expect, rel=1e-4)


@given(st.floats(0.8, 2.5), speeds, accels, jerks)
def test_the_ramp_rule_takes_the_physics_powers_in_one_pass_with_the_same_bits(
    m: float, v: float, a: float, j: float
) -> None:
    # Simpson's rule over the ramp, term by term with the scalar formula, in the same order
    from uavplan.power.kernel import PHYSICS, power_at

    assert QUAD.kind == PHYSICS
    total = ramp_time_s(v, a, j)
    h = total / 32
    acc = power_at(QUAD.kind, QUAD.params, m, 0.0) + power_at(QUAD.kind, QUAD.params, m, v)
    for i in range(1, 32):
        w = 4.0 if i % 2 == 1 else 2.0
        acc += w * power_at(QUAD.kind, QUAD.params, m, ramp_speed_ms(i * h, v, a, j))
    assert energy.ramp_energy_j(QUAD.kind, QUAD.params, m, v, a, j) == acc * h / 3.0


def test_leg_energy_tends_to_cruise_energy_with_instant_acceleration() -> None:
    fp = (
        default_params("ardupilot")
        .with_values(accel_ms2=1e4, jerk_ms3=1e6, start_delay_s=0.0, settle_s=0.0, speed_ratio=1.0)
        .packed()
    )
    e = energy.leg_energy_j(fp, QUAD.kind, QUAD.params, 1.5, 1000.0, 8.0)
    assert e == pytest.approx(float(QUAD.power_w(1.5, 8.0)) * 1000.0 / 8.0, rel=1e-3)


def test_climb_energy_is_hover_power_plus_lifting_the_weight() -> None:
    fp = default_params("px4").packed()
    e = energy.takeoff_energy_j(fp, QUAD.kind, QUAD.params, 1.5, 30.0)
    t = phases.takeoff_s(fp, 30.0)
    assert e == pytest.approx(float(QUAD.hover_power_w(1.5)) * t + 1.5 * energy.G_MS2 * 29.5)
    # a heavier drone spends more
    assert energy.takeoff_energy_j(fp, QUAD.kind, QUAD.params, 2.0, 30.0) > e


def test_vector_forms_agree_with_the_scalar_formulas() -> None:
    fp = default_params("px4").packed()
    d = np.array([5.0, 50.0, 500.0, 1500.0])
    v = np.array([3.0, 8.0, 5.0, 12.0])
    got = np.asarray(vector.leg_s(fp, d, v))
    assert got.shape == (4,)
    assert list(got) == [phases.leg_s(fp, x, y) for x, y in zip(d, v, strict=True)]
    arr = np.asarray(vector.arrival_s(fp, d, 8.0))
    assert list(arr) == [phases.arrival_s(fp, x, 8.0) for x in d]
    e = vector.leg_energy_j(fp, QUAD.kind, QUAD.params, 1.2, 500.0, 8.0)
    assert e == energy.leg_energy_j(fp, QUAD.kind, QUAD.params, 1.2, 500.0, 8.0)


def test_firmware_parameters_convert_units_and_carry_sources() -> None:
    fp = ardupilot.flight_params({"WPNAV_ACCEL": 500.0, "WPNAV_RADIUS": 100.0})
    assert fp.values["accel_ms2"] == 5.0
    assert fp.values["radius_m"] == 1.0
    assert "ardupilot.org" in fp.sources["WPNAV_ACCEL"]
    q = px4.flight_params({"MPC_ACC_HOR": 2.0})
    assert q.values["accel_ms2"] == 2.0
    assert "docs.px4.io" in q.sources["MPC_JERK_AUTO"]
    for p in (*ardupilot.PARAMETERS, *px4.PARAMETERS):
        assert p.unit and p.source.startswith("https://")


def test_bad_parameters_name_the_field() -> None:
    with pytest.raises(FlightParamsError, match=r"flight\.accel_ms2"):
        ardupilot.flight_params({"WPNAV_ACCEL": 0.0})
    with pytest.raises(FlightParamsError, match=r"flight\.fitted\.nope"):
        px4.flight_params(fitted={"nope": 1.0})
    with pytest.raises(FlightParamsError, match="firmware"):
        default_params("betaflight")


@given(
    st.sampled_from(["ardupilot", "px4"]),
    st.floats(0.0, 3000.0),
    st.floats(0.0, 500.0),
    st.floats(0.5, 15.0),
    st.floats(1.0, 2.5),
)
def test_leg_times_suit_the_solvers(
    fw: str, length: float, more: float, v: float, m: float
) -> None:
    """What the exact solver relies on: arrival and departure times non-decreasing in the
    distance, the next hold starting after the arrival, energies positive and growing with
    the distance and the mass. Growing with the distance holds to a few millijoules: at a
    low forward speed the rotors need less power than in the hover (translational lift), so
    a leg of a few centimetres can cost a little less than hovering the same time."""
    fp = default_params(fw).packed()
    assert phases.arrival_s(fp, length + more, v) >= phases.arrival_s(fp, length, v) - 1e-9
    assert phases.leg_s(fp, length + more, v) >= phases.leg_s(fp, length, v) - 1e-9
    assert phases.leg_s(fp, length, v) >= phases.arrival_s(fp, length, v)
    e = energy.leg_energy_j(fp, QUAD.kind, QUAD.params, m, length, v)
    assert e > 0
    assert energy.leg_energy_j(fp, QUAD.kind, QUAD.params, m, length + more, v) >= e - 1e-2
    assert energy.leg_energy_j(fp, QUAD.kind, QUAD.params, m + 0.1, length, v) > e


PURE = """
import json, sys
from uavplan._jit import HAVE_NUMBA
from uavplan.flight import default_params, energy, phases
from uavplan.power.profiles import load_profile
q = load_profile("quad-1kg").power
out = {"numba": HAVE_NUMBA, "rows": []}
for fw in ("ardupilot", "px4"):
    fp = default_params(fw).packed()
    for d, v in ((5.0, 3.0), (120.0, 8.0), (1500.0, 6.0)):
        out["rows"].append([phases.arrival_s(fp, d, v), phases.leg_s(fp, d, v),
                            energy.leg_energy_j(fp, q.kind, q.params, 1.3, d, v),
                            phases.takeoff_s(fp, 30.0), phases.landing_s(fp, 30.0, 5.0)])
print(json.dumps(out))
"""


def test_pure_python_flight_model_matches_compiled() -> None:
    import json
    import os
    import subprocess
    import sys

    env = dict(os.environ, UAVPLAN_PURE_PYTHON="1")
    res = subprocess.run(
        [sys.executable, "-c", PURE],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        check=True,
    )
    pure = json.loads(res.stdout)
    assert pure["numba"] is False
    rows = []
    for fw in ("ardupilot", "px4"):
        fp = default_params(fw).packed()
        for d, v in ((5.0, 3.0), (120.0, 8.0), (1500.0, 6.0)):
            rows.append(
                [
                    phases.arrival_s(fp, d, v),
                    phases.leg_s(fp, d, v),
                    energy.leg_energy_j(fp, QUAD.kind, QUAD.params, 1.3, d, v),
                    phases.takeoff_s(fp, 30.0),
                    phases.landing_s(fp, 30.0, 5.0),
                ]
            )
    for a, b in zip(pure["rows"], rows, strict=True):
        assert a == pytest.approx(b, rel=1e-12)
