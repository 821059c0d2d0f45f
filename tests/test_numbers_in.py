"""The one check of a number read from input, and the problem schema derived from the model."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.strategies import problems
from uavplan.errors import ProblemError
from uavplan.numbers_in import number, number_at
from uavplan.problem import Drone, Problem, Start, Waypoint, problem_from_dict
from uavplan.problem.reader import _DRONE, _START, _WP, ALIASES, JSON_ONLY


@given(st.floats(allow_nan=False, allow_infinity=False) | st.integers(-(10**15), 10**15))
def test_a_finite_number_passes_unchanged(x: float) -> None:
    assert number(x, "f", ValueError) == float(x)
    assert number(np.float64(x), "f", ValueError) == float(x)


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_the_limit_is_a_magnitude(x: float) -> None:
    if abs(x) <= 1e6:
        assert number(x, "f", ValueError, limit=1e6) == x
    else:
        with pytest.raises(ValueError, match=r"^f: .* is out of range \(at most 1e\+06"):
            number(x, "f", ValueError, limit=1e6)


@pytest.mark.parametrize(
    ("x", "message"),
    [
        (True, "must be a number, got True"),
        ("7", "must be a number, got '7'"),
        (None, "must be a number, got None"),
        (math.nan, "must be a finite number, got nan"),
        (-math.inf, "must be a finite number, got -inf"),
        (10**400, "must be a finite number, got 1000000000"),
    ],
)
def test_anything_else_is_one_line_naming_the_field(x: object, message: str) -> None:
    with pytest.raises(ProblemError) as info:
        number(x, "drone.battery_wh", ProblemError)
    text = str(info.value)
    assert text.startswith(f"drone.battery_wh: {message}") and "\n" not in text


def test_a_huge_integer_is_named_by_its_digits_under_a_limit() -> None:
    with pytest.raises(ValueError, match=r"^x: a 401-digit integer is out of range"):
        number(10**400, "x", ValueError, limit=1e12)


def test_text_cells_parse_and_say_when_they_do_not() -> None:
    assert number("2.5", "row.payload_kg", ValueError, text=True) == 2.5
    with pytest.raises(ValueError, match=r"^row\.payload_kg: not a number: 'heavy'$"):
        number("heavy", "row.payload_kg", ValueError, text=True)
    with pytest.raises(ValueError, match=r"^row\.x: must be finite, got 'inf'$"):
        number("inf", "row.x", ValueError, text=True, not_finite="must be finite")


def test_a_missing_field_takes_its_default_or_is_named() -> None:
    assert number_at({}, "service_s", "waypoints[0]", ValueError, 0.0) == 0.0
    assert number_at({"service_s": 4}, "service_s", "waypoints[0]", ValueError, 0.0) == 4.0
    with pytest.raises(ValueError, match=r"^waypoints\[0\]\.deadline_s: missing$"):
        number_at({}, "deadline_s", "waypoints[0]", ValueError)


def test_the_fields_a_problem_file_may_hold_are_the_model_fields() -> None:
    assert {f.name for f in dataclasses.fields(Waypoint)} == _WP
    assert {f.name for f in dataclasses.fields(Start)} == _START
    drone = {f.name for f in dataclasses.fields(Drone)} - {"power"}
    assert drone | JSON_ONLY["drone"] == _DRONE
    assert set(ALIASES.values()) <= drone


@given(problems(max_n=4), st.booleans())
def test_a_problem_written_and_read_back_writes_the_same_document(
    problem: Problem, started: bool
) -> None:
    if started:
        d = problem.drone
        energy = d.battery_wh * d.initial_charge
        problem = problem.replace(start=Start(x_m=0.0, y_m=0.0, energy_wh=energy, time_s=5.0))
    doc = problem.to_dict()
    again = problem_from_dict(json.loads(json.dumps(doc)))
    assert again.to_dict() == doc
    assert again.waypoints == problem.waypoints and again.start == problem.start
