"""Shared fixtures and problem builders for the tests."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

import uavplan
from uavplan.problem import Problem, problem_from_dict

DATA = Path(__file__).parent / "data"
EXAMPLES = Path(__file__).parent.parent / "src" / "uavplan" / "examples"

settings.register_profile(
    "default", deadline=None, max_examples=40, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("default")


def local_problem(waypoints: list[dict[str, Any]], **drone: Any) -> Problem:
    """A local-frame problem with the quad-1kg profile and drone overrides."""
    return problem_from_dict(
        {
            "name": "test",
            "depot": {"x_m": 0.0, "y_m": 0.0},
            "waypoints": waypoints,
            "drone": {"profile": "quad-1kg", **drone},
        }
    )


@st.composite
def problems(draw: st.DrawFn, max_n: int = 6, min_n: int = 1) -> Problem:
    """Random small problems: deliveries and pickups, deadlines from tight to loose,
    service times, partial charges (energy-short instances), and speed ranges that reach
    past the maximum-range speed so that speed trades against energy."""
    n = draw(st.integers(min_n, max_n))
    coord = st.floats(-1500, 1500, allow_nan=False)
    wps = []
    for i in range(n):
        wps.append(
            {
                "id": f"w{i}",
                "x_m": draw(coord),
                "y_m": draw(coord),
                "payload_kg": draw(st.floats(-0.1, 0.15, allow_nan=False)),
                "deadline_s": draw(st.floats(0, 900, allow_nan=False)),
                "app": draw(st.sampled_from(["a", "b", "c"])),
                "service_s": draw(st.sampled_from([0.0, 0.0, 5.0, 20.0])),
            }
        )
    drone = {
        "initial_charge": draw(st.sampled_from([1.0, 0.6, 0.35, 0.25])),
        "v_min_ms": draw(st.sampled_from([2.0, 3.0])),
        "v_max_ms": draw(st.sampled_from([8.0, 12.0, 14.0])),
        "speed_step_ms": draw(st.sampled_from([1.0, 2.0])),
    }
    return local_problem(wps, **drone)


@pytest.fixture(scope="session")
def campus() -> Problem:
    """The shipped WGS84 example: eight requests around Cambridge, one pickup."""
    return uavplan.load_problem(EXAMPLES / "campus_deliveries.json")


@pytest.fixture(scope="session")
def five_local() -> Problem:
    """The shipped local-frame example: five stops, wide speed range, 60 % charge."""
    return uavplan.load_problem(EXAMPLES / "five_stops_local.json")
