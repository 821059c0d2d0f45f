"""Choosing a sortie's load: earliest deadlines first within the maximum take-off mass, the
stop limit and the battery; what is not loaded is deferred with the rule that left it out."""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from uavplan.service.config import Config, config_from_dict
from uavplan.service.sortie import InFlightReplanUnsupported, StartState, plan_sortie

NOW = 1_800_000_000.0


def _cfg(**service: Any) -> Config:
    return config_from_dict({"service": {"method": "greedy", **service}})


def _row(i: int, payload: float, deadline_in: float, dlat: float = 0.002) -> dict[str, Any]:
    return {
        "id": f"r{i}",
        "app": f"app{i % 3}",
        "lat": 52.19826 + dlat * ((i % 5) - 2),
        "lon": 0.12056 + 0.003 * ((i % 4) - 1.5),
        "payload_kg": payload,
        "deadline": NOW + deadline_in,
        "service_s": 0.0,
        "created": NOW - 100 + i,
    }


def test_earliest_deadlines_load_first_within_the_mtow() -> None:
    rows = [_row(0, 0.4, 900), _row(1, 0.4, 300), _row(2, 0.4, 600), _row(3, 0.1, 1200)]
    sp = plan_sortie(rows, _cfg(), StartState(NOW, 1.0))
    assert {r["id"] for r in sp.loaded} == {"r1", "r2", "r3"}
    assert [(r["id"], why.split(":")[0]) for r, why in sp.deferred] == [("r0", "mtow")]
    assert sp.plan is not None and set(sp.plan.order) == {"r1", "r2", "r3"}
    arrivals = sp.predicted_arrivals()
    assert all(t > NOW for t in arrivals.values())


def test_stop_limit_defers_the_latest() -> None:
    rows = [_row(i, 0.01, 300 + 60 * i) for i in range(6)]
    sp = plan_sortie(rows, _cfg(max_stops=4), StartState(NOW, 1.0))
    assert [r["id"] for r in sp.loaded] == ["r0", "r1", "r2", "r3"]
    assert [r["id"] for r, _ in sp.deferred] == ["r4", "r5"]
    assert all("sortie full" in why for _, why in sp.deferred)


def test_low_battery_defers_with_a_battery_reason() -> None:
    far = [_row(i, 0.2, 600, dlat=0.03) for i in range(4)]
    sp = plan_sortie(far, _cfg(), StartState(NOW, 0.25))
    assert sp.deferred, "a nearly empty battery should not fly every far stop"
    assert all(why.startswith("battery") or why.startswith("cannot fly") for _, why in sp.deferred)
    if sp.plan is not None:
        assert sp.plan.feasible and not sp.plan.skipped


def test_in_flight_start_is_not_available_yet() -> None:
    with pytest.raises(InFlightReplanUnsupported):
        plan_sortie([_row(0, 0.1, 600)], _cfg(), StartState(NOW, 0.8, position=(52.2, 0.12)))


@given(
    st.lists(
        st.tuples(
            st.floats(-0.5, 0.9).map(lambda x: round(x, 3)),
            st.floats(30, 1500),
        ),
        min_size=1,
        max_size=9,
    ),
    st.floats(0.3, 1.0),
)
def test_load_is_a_partition_within_the_limits(
    specs: list[tuple[float, float]], charge: float
) -> None:
    cfg = _cfg(max_stops=6)
    rows = [_row(i, p, d) for i, (p, d) in enumerate(specs)]
    sp = plan_sortie(rows, cfg, StartState(NOW, charge))
    loaded = {r["id"] for r in sp.loaded}
    deferred = {r["id"] for r, _ in sp.deferred}
    assert loaded.isdisjoint(deferred)
    assert loaded | deferred == {r["id"] for r in rows}
    assert all(why for _, why in sp.deferred)
    capacity = cfg.drone.max_takeoff_mass_kg - cfg.drone.empty_mass_kg
    assert sum(abs(r["payload_kg"]) for r in sp.loaded) <= capacity + 1e-9
    assert len(sp.loaded) <= 6
    if sp.plan is not None:
        assert sp.plan.feasible
        assert set(sp.plan.order) == loaded
    else:
        assert not loaded
