"""Power models: hand-computed values, shape of the curves, limits, vectorization."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavplan import power
from uavplan.power import physics, thrust_current
from uavplan.power.models import tabulate, thrust_current_model

QUAD = power.load("quad-1kg")
P = {
    k: float(v["value"])
    for k, v in power.load_profile("quad-1kg").raw["power_model"]["params"].items()
}


def test_hover_power_matches_hand_computation() -> None:
    # Hover at 1.0 kg: T = m g; induced velocity sqrt(T / (2 rho A)); kappa T w induced;
    # profile (sigma Cd0 / 8) rho A_r (Omega R)^3 per rotor,
    # with Omega R = sqrt(T / (n C_T rho A_r)).
    m = 1.0
    t = m * P["g_ms2"]
    a_rotor = math.pi * P["rotor_radius_m"] ** 2
    a_disk = P["n_rotors"] * a_rotor
    w = math.sqrt(t / (2 * P["air_density_kgm3"] * a_disk))
    induced = P["induced_power_factor"] * t * w
    tip = math.sqrt(t / (P["n_rotors"] * P["thrust_coefficient"] * P["air_density_kgm3"] * a_rotor))
    profile = (
        P["n_rotors"]
        * P["blade_solidity"]
        * P["blade_drag_coefficient"]
        / 8
        * P["air_density_kgm3"]
        * a_rotor
        * tip**3
    )
    expected = (induced + profile) / P["electrical_efficiency"] + P["avionics_power_w"]
    assert QUAD.hover_power_w(m) == pytest.approx(expected, rel=1e-12)
    assert 60 < expected < 150  # a plausible hover power for a 1 kg quadrotor


def test_forward_flight_momentum_equation_is_solved() -> None:
    # At speed, the induced velocity returned must satisfy Glauert's equation.
    m, v = 1.4, 9.0
    cda = P["body_drag_area_m2"] + P["parcel_drag_coefficient"] * (
        (m - 1.0) / P["parcel_density_kgm3"]
    ) ** (2 / 3)
    drag = 0.5 * P["air_density_kgm3"] * v * v * cda
    weight = m * P["g_ms2"]
    thrust = math.hypot(weight, drag)
    a_disk = P["n_rotors"] * math.pi * P["rotor_radius_m"] ** 2
    # solve for w by bisection, independently of the model's Newton iteration
    lo, hi = 0.0, 20.0
    for _ in range(200):
        mid = (lo + hi) / 2
        f = (
            2
            * P["air_density_kgm3"]
            * a_disk
            * mid
            * math.hypot(v * weight / thrust, v * drag / thrust + mid)
        )
        lo, hi = (mid, hi) if f < thrust else (lo, mid)
    w = lo
    a_rotor = math.pi * P["rotor_radius_m"] ** 2
    tip = math.sqrt(
        thrust / (P["n_rotors"] * P["thrust_coefficient"] * P["air_density_kgm3"] * a_rotor)
    )
    mu = v * weight / thrust / tip
    profile = (
        P["n_rotors"]
        * P["blade_solidity"]
        * P["blade_drag_coefficient"]
        / 8
        * P["air_density_kgm3"]
        * a_rotor
        * tip**3
        * (1 + 4.65 * mu * mu)
    )
    mech = P["induced_power_factor"] * thrust * w + drag * v + profile
    expected = mech / P["electrical_efficiency"] + P["avionics_power_w"]
    assert QUAD.power_w(m, v) == pytest.approx(expected, rel=1e-9)


def test_energy_per_metre_is_u_shaped_and_its_minimum_lies_above_8_ms() -> None:
    v = np.arange(1.0, 15.01, 0.25)
    for m in (1.0, 1.5, 2.0):
        epm = QUAD.energy_per_m_j(np.full_like(v, m), v)
        k = int(np.argmin(epm))
        assert 0 < k < v.size - 1  # interior minimum: U-shaped
        assert np.all(np.diff(epm[: k + 1]) < 0) and np.all(np.diff(epm[k:]) > 0)
        # physics' answer for quad-1kg: the maximum-range speed is above the paper's 8 m/s
        assert QUAD.best_range_speed_ms(m) > 8.0


def test_power_grows_with_mass_at_every_speed() -> None:
    m = np.linspace(1.0, 2.0, 41)
    for v in (0.0, 3.0, 8.0, 14.0):
        pw = np.asarray(QUAD.power_w(m, v))
        assert np.all(np.diff(pw) > 0)


def test_max_speed_closed_form_and_cap() -> None:
    # with a tight thrust limit the closed form binds below the cap
    params = dict(P, max_thrust_n=18.0, v_cap_ms=40.0)
    model = power.physics_model(params)
    m = 1.5
    usable = 0.9 * 18.0
    weight = m * P["g_ms2"]
    cda = P["body_drag_area_m2"] + P["parcel_drag_coefficient"] * (
        0.5 / P["parcel_density_kgm3"]
    ) ** (2 / 3)
    expected = math.sqrt(2 * math.sqrt(usable**2 - weight**2) / (P["air_density_kgm3"] * cda))
    assert model.max_speed_ms(m) == pytest.approx(expected, rel=1e-12)
    assert model.max_speed_ms(1.6) < model.max_speed_ms(1.2)  # heavier, slower
    assert model.max_speed_ms(m) < 40.0
    assert model.max_speed_ms(usable / P["g_ms2"] + 0.01) == 0.0  # cannot lift
    assert QUAD.max_speed_ms(1.0) == P["v_cap_ms"]


def test_vectorized_over_arrays() -> None:
    m = np.array([[1.0], [1.5]])
    v = np.array([3.0, 6.0, 9.0])
    out = QUAD.power_w(m, v)
    assert isinstance(out, np.ndarray) and out.shape == (2, 3)
    for i in range(2):
        for j in range(3):
            assert out[i, j] == QUAD.power_w(float(m[i, 0]), float(v[j]))
    assert np.asarray(QUAD.max_speed_ms(np.array([1.0, 1.5]))).shape == (2,)


@settings(max_examples=60, deadline=None)
@given(
    mass_kg=st.floats(0.3, 3.0),
    speeds=st.lists(st.floats(0.0, 25.0), min_size=1, max_size=12),
    scale=st.floats(0.5, 2.0),
)
def test_the_physics_row_gives_the_formulas_bits(
    mass_kg: float, speeds: list[float], scale: float
) -> None:
    # power_row's one-pass physics row must equal physics_power at every level, bit for bit
    params = dict(P, rotor_radius_m=P["rotor_radius_m"] * scale)
    vec = physics.pack(params)
    levels = np.array(speeds)
    out = np.full(levels.size + 1, -1.0)
    physics.physics_power_row(vec, mass_kg, levels, levels.size, out)
    for k, v in enumerate(speeds):
        assert out[k] == physics.physics_power(vec, mass_kg, v)
    assert out[-1] == -1.0  # nothing past count written


@settings(max_examples=40, deadline=None)
@given(
    masses=st.lists(st.floats(0.3, 3.0), min_size=1, max_size=9),
    speeds=st.lists(st.floats(0.0, 25.0), min_size=1, max_size=12),
    scale=st.floats(0.5, 2.0),
)
def test_the_physics_grid_gives_the_formulas_bits(
    masses: list[float], speeds: list[float], scale: float
) -> None:
    # power_grid (a physics row per mass) must equal physics_power and power_at, bit for bit
    from uavplan.power.kernel import CODES, power_at
    from uavplan.solvers._kernels.common import power_grid

    params = dict(P, rotor_radius_m=P["rotor_radius_m"] * scale)
    vec = physics.pack(params)
    ms, vs = np.array(masses), np.array(speeds)
    via = np.full((ms.size, vs.size), -1.0)
    power_grid(CODES["physics"], vec, ms, vs, via)
    for g, m in enumerate(masses):
        for k, v in enumerate(speeds):
            assert via[g, k] == physics.physics_power(vec, m, v)
            assert via[g, k] == power_at(CODES["physics"], vec, m, v)


TC_SPEC = {
    "thrust_fraction": {
        "intercept": 0.1,
        "mass_coef": 0.3,
        "speed_coef": 0.01,
        "mass_speed_coef": 0.002,
        "speed_knots": [[5.0, 0.02]],
        "mass_knots": [[1.5, 0.1]],
    },
    "current_curve": {"thrust_fraction": [0.0, 0.5, 1.0], "current_a": [1.0, 5.0, 15.0]},
    "max_thrust_fraction": 0.8,
    "voltage_v": 11.1,
    "current_scale": 2.0,
    "v_cap_ms": 20.0,
}


def test_thrust_current_model_by_hand() -> None:
    model = thrust_current_model(TC_SPEC)
    m, v = 1.6, 7.0
    f = 0.1 + 0.3 * m + 0.01 * v + 0.002 * m * v + 0.02 * (v - 5.0) + 0.1 * (m - 1.5)
    current = 5.0 + (15.0 - 5.0) * (f - 0.5) / 0.5
    assert model.power_w(m, v) == pytest.approx(11.1 * 2.0 * current, rel=1e-12)
    # below the knots the hinges are off
    m2, v2 = 1.0, 2.0
    f2 = 0.1 + 0.3 + 0.02 + 0.004
    assert model.power_w(m2, v2) == pytest.approx(11.1 * 2.0 * (1.0 + 4.0 * f2 / 0.5), rel=1e-12)
    assert model.hover_power_w(m2) == model.power_w(m2, 0.0)


def test_thrust_current_max_speed_is_where_fraction_hits_limit() -> None:
    model = thrust_current_model(TC_SPEC)
    vmax = float(model.max_speed_ms(1.2))
    f = thrust_current.thrust_fraction(model.params, 1.2, vmax)
    assert f == pytest.approx(0.8, abs=1e-9)
    assert float(model.max_speed_ms(3.0)) == 0.0  # hover needs more than 0.8
    assert float(model.max_speed_ms(1.0)) > float(model.max_speed_ms(1.4))


def test_thrust_current_rejects_bad_curve() -> None:
    bad = dict(TC_SPEC, current_curve={"thrust_fraction": [0.0, 0.0], "current_a": [1.0, 2.0]})
    with pytest.raises(ValueError, match="thrust_fraction"):
        thrust_current_model(bad)


def test_table_model_reproduces_grid_points_and_interpolates() -> None:
    mg = np.linspace(1.0, 2.0, 11)
    vg = np.linspace(0.0, 15.0, 31)
    tab = tabulate(QUAD, mg, vg)
    assert tab.power_w(1.3, 7.5) == pytest.approx(QUAD.power_w(1.3, 7.5), rel=1e-12)
    mid = tab.power_w(1.35, 7.75)
    corners = [QUAD.power_w(a, b) for a in (1.3, 1.4) for b in (7.5, 8.0)]
    assert mid == pytest.approx(sum(corners) / 4, rel=1e-12)
    assert tab.max_speed_ms(1.5) == pytest.approx(QUAD.max_speed_ms(1.5))


def test_shipped_profiles_load_by_name_and_document_sources() -> None:
    assert "quad-1kg" in power.shipped_profiles()
    prof = power.load_profile("quad-1kg")
    assert prof.empty_mass_kg == 1.0
    assert prof.battery_wh == pytest.approx(4000 * 11.1 / 1000)
    assert (prof.v_min_ms, prof.v_max_ms) == (3.0, 8.0)
    for name, spec in prof.raw["power_model"]["params"].items():
        assert spec["source"] and spec["unit"], name
    assert physics.PARAM_NAMES == tuple(prof.raw["power_model"]["params"])


def test_unknown_profile_is_a_clear_error() -> None:
    with pytest.raises(power.ProfileError, match="unknown profile 'nope'"):
        power.load("nope")


def test_every_family_code_dispatches_to_its_own_formulas() -> None:
    # The compiled dispatch is generated from kernel.FAMILIES: code c must call row c's
    # formulas, so each shipped profile gives exactly its family's numbers through power_at.
    from uavplan.power import kernel

    seen = set()
    for name in power.shipped_profiles():
        model = power.load(name)
        fam = kernel.FAMILIES[model.kind]
        seen.add(model.kind)
        for m, v in ((1.0, 0.0), (1.3, 4.5), (1.6, 8.0)):
            assert kernel.power_at(model.kind, model.params, m, v) == fam.power(model.params, m, v)
            assert kernel.max_speed_at(model.kind, model.params, m) == fam.max_speed(
                model.params, m
            )
    assert seen <= set(range(len(kernel.FAMILIES)))
    assert kernel.CODES == {f.name: c for c, f in enumerate(kernel.FAMILIES)}


def test_every_profile_type_has_one_reader_and_a_family() -> None:
    from uavplan.power import kernel
    from uavplan.power.models import MODEL_TYPES, SPEC_READERS

    assert MODEL_TYPES == tuple(SPEC_READERS)
    for family in kernel.FAMILIES:
        assert any(t.startswith(family.name) for t in MODEL_TYPES), family.name
    with pytest.raises(ValueError, match=r"power_model\.type: unknown 'nope' \(known: physics"):
        power.models.from_spec({"type": "nope"}, "x")
