"""The flight model against every shipped SITL flight: the accuracy a plan needs."""

from __future__ import annotations

import pytest

from tests.helpers import DATA
from uavplan.flight.accuracy import (
    LANDING_S,
    MEDIAN_PCT,
    FlightAccuracy,
    evaluate,
    pooled,
    stop_bound_s,
)
from uavplan.flight.fit import load_flight
from uavplan.flight.shipped import shipped_fit

SITL = DATA / "sitl"
PATHS = sorted(SITL.glob("*.csv.gz")) + sorted((SITL / "px4").glob("*.csv.gz"))


@pytest.fixture(scope="module")
def accs() -> list[FlightAccuracy]:
    flights = [load_flight(p) for p in PATHS]
    return evaluate(flights, {fw: shipped_fit(fw) for fw in ("ardupilot", "px4")})


def test_all_fifteen_flights_are_covered(accs: list[FlightAccuracy]) -> None:
    assert sum(a.firmware == "ardupilot" for a in accs) == 14
    assert sum(a.firmware == "px4" for a in accs) == 1
    assert all(a.stops and a.landing is not None for a in accs)


@pytest.mark.parametrize("name", [p.name.removesuffix(".csv.gz") for p in PATHS])
def test_every_stop_and_the_landing_within_bounds(accs: list[FlightAccuracy], name: str) -> None:
    for a in (x for x in accs if x.name == name):
        assert a.median_abs_pct <= MEDIAN_PCT, a.name
        for r in a.stops:
            assert abs(r.error_s) <= stop_bound_s(r.flown_s), (a.name, r.event, r.error_s)
        assert a.landing is not None
        assert abs(a.landing.error_s) <= LANDING_S, a.name


def test_pooled_median_error_is_well_under_one_percent(accs: list[FlightAccuracy]) -> None:
    p = pooled(accs)
    assert p["stops"] >= 70
    assert p["median_abs_pct"] <= MEDIAN_PCT
    assert p["corners"] >= 15  # corners are reported too, without a bound
