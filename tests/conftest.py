"""Shared fixtures and the hypothesis profile of the tests.

Helpers live in :mod:`tests.helpers` and strategies in :mod:`tests.strategies`; their names
are importable from here as well.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, settings

import uavplan
from tests.helpers import DATA, EXAMPLES, local_problem
from tests.strategies import problems
from uavplan.problem import Problem

__all__ = ["DATA", "EXAMPLES", "local_problem", "problems"]

settings.register_profile(
    "default", deadline=None, max_examples=40, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("default")


@pytest.fixture(scope="session")
def campus() -> Problem:
    """The shipped WGS84 example: eight requests around Cambridge, one pickup."""
    return uavplan.load_problem(EXAMPLES / "campus_deliveries.json")


@pytest.fixture(scope="session")
def five_local() -> Problem:
    """The shipped local-frame example: five stops, wide speed range, 60 % charge."""
    return uavplan.load_problem(EXAMPLES / "five_stops_local.json")
