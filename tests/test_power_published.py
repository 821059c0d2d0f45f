"""Published power models as profiles: Liu et al. 2017 and Dorling et al. 2017, by hand."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from uavplan import power
from uavplan.power import liu
from uavplan.power.models import dorling_model, liu_model

LIU = power.load("liu-2017-iris")
LIU_PARAMS = {
    k: float(v["value"])
    for k, v in power.load_profile("liu-2017-iris").raw["power_model"]["params"].items()
}


def test_liu_cruise_power_matches_hand_computation() -> None:
    # m = 1.282 kg IRIS+ + 0.3 kg parcel, V = 6 m/s, alpha = 10 degrees:
    # V cos a = 6 x 0.98480775 = 5.90884652 m/s
    # T = 1.582 x 9.80665 - 0.0279 x 5.90884652^2 = 15.51412 - 0.97411 = 14.540007 N
    # P = (0.8554 / 0.3051 + 0.3177) x 14.540007^1.5 + 0.0296 x 6^3 = 179.4518 W
    assert LIU.power_w(1.582, 6.0) == pytest.approx(179.45184272758766, rel=1e-9)
    assert LIU.power_w(1.582, 6.0) == pytest.approx(
        (2.8036709275647334 + 0.3177) * 14.540006665841316**1.5 + 0.0296 * 216, rel=1e-12
    )
    # hover: (c1 + c2) (m g)^1.5 = 3.1213709 x 12.572125^1.5 = 139.142 W
    assert LIU.hover_power_w(1.282) == pytest.approx(139.14206108156762, rel=1e-9)


def test_liu_is_free_of_the_known_public_copy_bugs() -> None:
    p = LIU.power_w(1.582, 6.0)
    # 3/2 as integer division (T^1): 51.78 W
    assert abs(p - 51.778354093354515) > 100
    # alpha = 10 degrees passed to cos as radians: 184.24 W
    assert abs(p - 184.24004203882777) > 4
    # g missing from the weight term: 7.87 W
    assert abs(p - 7.872977418382909) > 100
    assert liu.pack(LIU_PARAMS)[liu.ALPHA] == pytest.approx(math.radians(10.0))
    assert liu.pack(LIU_PARAMS)[liu.C1] == pytest.approx(2.8037, abs=1e-4)  # c1 = k1 / k2


def test_liu_max_speed_closed_form() -> None:
    # a weak vehicle so that the thrust limit binds: sqrt((mg)^2 + (c4 V^2)^2) = 0.9 x 20 N
    model = liu_model(dict(LIU_PARAMS, max_thrust_n=20.0, v_cap_ms=50.0))
    m = 1.5
    drag = math.sqrt((0.9 * 20.0) ** 2 - (m * 9.80665) ** 2)
    assert model.max_speed_ms(m) == pytest.approx(math.sqrt(drag / 0.0296), rel=1e-12)
    assert model.max_speed_ms(1.7) < model.max_speed_ms(1.5)
    assert model.max_speed_ms(0.9 * 20.0 / 9.80665 + 0.01) == 0.0
    assert LIU.max_speed_ms(1.282) == 15.0  # the airframe cap binds for the IRIS+


def test_liu_energy_per_metre_minimum_lies_above_8_ms() -> None:
    # the c5 body-lift term makes power fall with speed up to ~9-10 m/s
    assert LIU.best_endurance_speed_ms(1.282) == pytest.approx(9.16, abs=0.02)
    assert LIU.best_range_speed_ms(1.282) > 8.0


DORLING = power.load("dorling-2017")
DORLING_LIN = power.load("dorling-2017-linear")


def test_dorling_hover_power_matches_hand_computation() -> None:
    # sqrt(g^3 / (2 rho s n)) = sqrt(9.81^3 / (2 x 1.204 x 0.2 x 6)) = 18.075264 W/kg^1.5
    k = math.sqrt(9.81**3 / (2 * 1.204 * 0.2 * 6))
    assert k == pytest.approx(18.07526390055622, rel=1e-12)
    assert DORLING.power_w(2.5, 5.0) == pytest.approx(2.5**1.5 * k, rel=1e-12)
    assert DORLING.power_w(2.5, 5.0) == pytest.approx(71.44875404297112, rel=1e-12)
    # no speed term
    assert DORLING.power_w(3.0, 0.0) == DORLING.power_w(3.0, 8.0)


def test_dorling_linear_approximation() -> None:
    # 46.7 W/kg x (m - 1.5 kg) + 26.9 W
    assert DORLING_LIN.power_w(2.5, 3.0) == pytest.approx(73.6, rel=1e-12)
    assert DORLING_LIN.power_w(4.0, 3.0) == pytest.approx(46.7 * 2.5 + 26.9, rel=1e-12)
    # the line approximates the hover power within 5 % for 0.5-3 kg above the frame
    m = np.linspace(2.0, 4.5, 26)
    exact = np.asarray(DORLING.power_w(m, 0.0))
    line = np.asarray(DORLING_LIN.power_w(m, 0.0))
    assert np.max(np.abs(line - exact) / exact) < 0.05


def test_dorling_fastest_level_is_cheapest_and_max_speed_is_the_cap() -> None:
    prof = power.load_profile("dorling-2017")
    assert DORLING.best_range_speed_ms(3.0, v_lo=prof.v_min_ms, v_hi=prof.v_max_ms) == (
        pytest.approx(prof.v_max_ms)
    )
    assert DORLING.max_speed_ms(3.0) == 15.0
    assert DORLING.max_speed_ms(0.9 * 130.0 / 9.81 + 0.01) == 0.0


def test_dorling_builder_validates() -> None:
    params = {
        k: v["value"]
        for k, v in power.load_profile("dorling-2017").raw["power_model"]["params"].items()
    }
    with pytest.raises(ValueError, match="missing"):
        dorling_model({k: v for k, v in params.items() if k != "n_rotors"})
    with pytest.raises(ValueError, match="unknown"):
        dorling_model({**params, "speed": 1.0})
    with pytest.raises(ValueError, match="positive"):
        dorling_model({**params, "rotor_disk_area_m2": 0.0})


def test_unknown_model_type_names_the_known_ones() -> None:
    from uavplan.power.models import from_spec

    with pytest.raises(ValueError, match="liu2017"):
        from_spec({"type": "nope"}, "x")


def test_published_profiles_run_in_the_planner(tmp_path: Path) -> None:
    import uavplan
    from uavplan.cli import example_path

    doc = json.loads(example_path("five_stops_local.json").read_text())
    for w in doc["waypoints"]:
        w["payload_kg"] = 0.05 if w.get("payload_kg", 0) >= 0 else -0.05
    for name in ("liu-2017-iris", "dorling-2017", "dorling-2017-linear"):
        doc["drone"] = name
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(doc))
        problem = uavplan.load_problem(path)
        plan = uavplan.solve(problem, method="greedy")
        again = uavplan.evaluate(problem, plan.order, plan.speeds_ms)
        assert again.energy_wh == pytest.approx(plan.energy_wh, rel=1e-12)
        assert plan.feasible
