"""Invariants of every shipped profile: monotone in mass, max speed non-increasing, minima.

The exact solver's energy bound relies on power growing with mass at each speed; the
evaluator on the thrust-limited maximum speed never growing with mass.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavplan import power

NAMES = power.shipped_profiles()
PROFILES = {n: power.load_profile(n) for n in NAMES}


def test_the_issue_profiles_are_shipped() -> None:
    for name in (
        "quad-1kg",
        "paper-1kg",
        "crazyflie21",
        "liu-2017-iris",
        "dorling-2017",
        "dorling-2017-linear",
    ):
        assert name in NAMES
        assert power.load(name).name == name


@st.composite
def _profile_mass_pair(draw: st.DrawFn) -> tuple[str, float, float, float]:
    name = draw(st.sampled_from(NAMES))
    p = PROFILES[name]
    lo, hi = p.empty_mass_kg, p.max_takeoff_mass_kg
    a = draw(st.floats(lo, hi))
    b = draw(st.floats(lo, hi))
    v = draw(st.floats(0.0, max(p.v_max_ms, float(p.power.max_speed_ms(hi)))))
    return name, min(a, b), max(a, b), v


@settings(max_examples=300, deadline=None)
@given(_profile_mass_pair())
def test_power_does_not_fall_with_mass(case: tuple[str, float, float, float]) -> None:
    name, m1, m2, v = case
    model = PROFILES[name].power
    assert float(model.power_w(m2, v)) >= float(model.power_w(m1, v))


@settings(max_examples=300, deadline=None)
@given(_profile_mass_pair())
def test_max_speed_does_not_grow_with_mass(case: tuple[str, float, float, float]) -> None:
    name, m1, m2, _ = case
    model = PROFILES[name].power
    assert float(model.max_speed_ms(m2)) <= float(model.max_speed_ms(m1))


@pytest.mark.parametrize("name", NAMES)
def test_power_grows_strictly_with_mass_on_a_grid(name: str) -> None:
    p = PROFILES[name]
    m = np.linspace(p.empty_mass_kg, p.max_takeoff_mass_kg, 21)
    for v in np.arange(0.0, p.v_max_ms + 1e-9, 0.5):
        assert np.all(np.diff(np.asarray(p.power.power_w(m, v))) > 0), (name, v)


@settings(max_examples=200, deadline=None)
@given(_profile_mass_pair(), st.floats(0.0, 1.0))
def test_energy_optimal_speed_is_a_minimum(case: tuple[str, float, float, float], t: float) -> None:
    name, m, _, _ = case
    model = PROFILES[name].power
    top = float(model.max_speed_ms(m))
    if top <= 0.5:
        return
    best = model.best_range_speed_ms(m, v_lo=0.5)
    other = 0.5 + t * (top - 0.5)
    assert float(model.energy_per_m_j(m, best)) <= float(model.energy_per_m_j(m, other)) + 1e-9
    end = model.best_endurance_speed_ms(m)
    assert float(model.power_w(m, end)) <= float(model.power_w(m, t * top)) + 1e-9


def _numbers_without_source(node: Any, where: str, out: list[str]) -> None:
    if isinstance(node, Mapping):
        if "value" in node:
            if not ("unit" in node and "source" in node):
                out.append(where)
            return
        if "source" in node:  # a block (coefficients, curve) with one source for all
            return
        for k, v in node.items():
            _numbers_without_source(v, f"{where}.{k}", out)
    elif isinstance(node, int | float) and not isinstance(node, bool):
        out.append(where)


@pytest.mark.parametrize("name", NAMES)
def test_every_number_carries_its_unit_and_source(name: str) -> None:
    raw = dict(PROFILES[name].raw)
    raw.pop("calibration", None)  # fit errors and checksums, described in place
    missing: list[str] = []
    _numbers_without_source(raw, name, missing)
    assert missing == []


@pytest.mark.parametrize("name", NAMES)
def test_show_prints_and_plots_every_profile(name: str, tmp_path: Any) -> None:
    from uavplan.cli import main

    png = tmp_path / "p.png"
    assert main(["power", "show", name, "--png", str(png)]) == 0
    assert png.stat().st_size > 10_000


def test_compiled_and_pure_python_formulas_agree_exactly() -> None:
    import json
    import os
    import subprocess
    import sys

    code = (
        "import json; from uavplan import power\n"
        "out = {}\n"
        "for n in power.shipped_profiles():\n"
        "    p = power.load_profile(n)\n"
        "    m = [p.empty_mass_kg, p.max_takeoff_mass_kg]\n"
        "    out[n] = [float(p.power.power_w(x, v)) for x in m for v in (0.0, 3.3, 7.9)]"
        " + [float(p.power.max_speed_ms(x)) for x in m]\n"
        "print(json.dumps(out))\n"
    )
    env = dict(os.environ, UAVPLAN_PURE_PYTHON="1")
    pure = json.loads(
        subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        ).stdout
    )
    for n, vals in pure.items():
        p = PROFILES[n]
        m = [p.empty_mass_kg, p.max_takeoff_mass_kg]
        compiled = [float(p.power.power_w(x, v)) for x in m for v in (0.0, 3.3, 7.9)]
        compiled += [float(p.power.max_speed_ms(x)) for x in m]
        assert vals == compiled, n


def test_poly_and_table_sections_build_and_validate() -> None:
    from uavplan.power.models import from_spec

    poly = from_spec(
        {
            "type": "poly",
            "coefficients": [[10, 0, 0, 0], [5, 0, 0, 0]],
            "v_cap_ms": 9.0,
            "max_mass_kg": 2.0,
        },
        "p",
    )
    assert float(poly.power_w(1.5, 4.0)) == pytest.approx(17.5)
    assert float(poly.max_speed_ms(1.9)) == 9.0 and float(poly.max_speed_ms(2.1)) == 0.0
    with pytest.raises(ValueError, match="coefficients"):
        from_spec({"type": "poly", "coefficients": [[1, 2]], "v_cap_ms": 1, "max_mass_kg": 1}, "p")
    with pytest.raises(ValueError, match="missing field 'v_cap_ms'"):
        from_spec({"type": "poly", "coefficients": [[0] * 4] * 2, "max_mass_kg": 1}, "p")
    table = from_spec(
        {
            "type": "table",
            "mass_grid_kg": [1, 2],
            "speed_grid_ms": [0, 10],
            "power_w": [[100, 120], [200, 240]],
            "max_speed_ms": [10, 8],
        },
        "t",
    )
    assert float(table.power_w(1.5, 5.0)) == pytest.approx(165.0)
    with pytest.raises(ValueError, match="grids"):
        from_spec(
            {
                "type": "table",
                "mass_grid_kg": [1],
                "speed_grid_ms": [0, 1],
                "power_w": [[1, 1]],
                "max_speed_ms": [1],
            },
            "t",
        )


def test_show_rejects_bad_masses(capsys: pytest.CaptureFixture[str]) -> None:
    from uavplan.cli import main

    assert main(["power", "show", "quad-1kg", "--masses", "1,x"]) == 2
    assert capsys.readouterr().err.startswith("error: --masses:")
    assert main(["power", "show", "quad-1kg", "--masses", "1.0,1.5"]) == 0
