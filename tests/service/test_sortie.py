"""Choosing a sortie's load: earliest deadlines first within the maximum take-off mass, the
stop limit and the battery; what is not loaded is deferred with the rule that left it out."""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from uavplan.service.config import Config, config_from_dict
from uavplan.service.remainder import remainder_items
from uavplan.service.sortie import CannotKeepReserve, StartState, plan_sortie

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


def _in_flight(energy_wh: float = 30.0, **kw: Any) -> StartState:
    return StartState(
        NOW,
        energy_wh / 40.0,
        position=(52.2001, 0.1189),
        energy_wh=energy_wh,
        **kw,
    )


def test_in_flight_keeps_the_parcels_on_board_in_their_bays() -> None:
    cfg = _cfg()
    rows = [_row(0, 0.1, 900), _row(1, 0.2, 900), _row(2, -0.05, 900), _row(3, 0.1, 60)]
    start = _in_flight(on_board=("r0", "r1"), bays={"r0": "bay7", "r1": "bay3"}, carried_kg=0.04)
    sp = plan_sortie(rows, cfg, start)
    assert sp.plan is not None and sp.plan.feasible
    # the new delivery (r3) is not on board: it waits; the pickup joins
    assert set(sp.plan.order) == {"r0", "r1", "r2"}
    assert [r["id"] for r, _ in sp.deferred] == ["r3"]
    assert sp.deferred[0][1].startswith("not on board")
    bays = {w.id: w.bay for w in sp.plan.problem.waypoints}
    assert bays["r0"] == "bay7" and bays["r1"] == "bay3"
    st0 = sp.plan.problem.start
    assert st0 is not None and st0.energy_wh == 30.0 and st0.carried_kg == 0.04
    # the remainder: no take-off, one current item, numbered 0..n-1 (home first on ArduPilot)
    for fw, first in (("px4", 0), ("ardupilot", 1)):
        items = remainder_items(sp.plan, cfg.autopilot.mission_options(fw))
        assert [it.seq for it in items] == list(range(len(items)))
        assert [it.seq for it in items if it.current] == [first]
        assert all(it.command != 22 for it in items)
        assert items[-1].command == 21  # NAV_LAND at the depot


def test_in_flight_without_energy_for_the_way_home_cannot_keep_the_reserve() -> None:
    cfg = _cfg()
    start = _in_flight(energy_wh=cfg.drone.reserve_wh * 0.9, on_board=("r0",))
    with pytest.raises(CannotKeepReserve):
        plan_sortie([_row(0, 0.1, 900)], cfg, start)


def test_in_flight_a_parcel_out_of_reach_comes_back() -> None:
    far = {**_row(0, 0.3, 900), "lat": 52.23, "lon": 0.16}
    cfg = _cfg()
    # enough above the reserve for the 200 m home, not for the 4 km to the stop and back
    start = _in_flight(energy_wh=cfg.drone.reserve_wh + 1.0, on_board=("r0",), bays={"r0": "bay1"})
    sp = plan_sortie([far], cfg, start)
    assert sp.plan is None and not sp.loaded  # nothing to visit: fly home
    assert sp.deferred and "comes back" in sp.deferred[0][1]
    assert sp.start.carried_kg == pytest.approx(0.3) and sp.start.on_board == ()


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
