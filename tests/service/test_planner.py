"""The planner loop with a scripted vehicle (a fake link, unit-test only): dispatch, mission
sequence numbers mapped back to requests, delivery times and met/missed, energy drift, a
failed upload, and recovery after a restart."""

from __future__ import annotations

import asyncio
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from uavplan.formats.mavlink_items import MAV_CMD_NAV_WAYPOINT, MissionItem, upload_items
from uavplan.service.clock import Clock
from uavplan.service.config import config_from_dict
from uavplan.service.journal import Journal
from uavplan.service.planner import DispatchError, LinkError, Service, VehicleState, stops_of
from uavplan.service.sortie import StartState, plan_sortie

FIELDS = [
    {"lat": 52.2008, "lon": 0.1078, "payload_kg": 0.11, "deadline_in": 400, "app": "a"},
    {"lat": 52.2043, "lon": 0.1167, "payload_kg": 0.07, "deadline_in": 60, "app": "b"},
    {"lat": 52.2025, "lon": 0.1290, "payload_kg": -0.05, "deadline_in": 900, "app": "a"},
]


class ScriptedVehicle:
    """Records uploads; the test moves ``state`` by hand."""

    def __init__(self, fail: bool = False, fw: str = "px4") -> None:
        self.fail = fail
        self.fw = fw
        self.uploads: list[list[MissionItem]] = []
        self.releases: list[list[float]] = []
        self._state = VehicleState(
            connected=True, firmware=fw, charge=1.0, lat=52.19826, lon=0.12056
        )

    def state(self) -> VehicleState:
        return replace(self._state)

    def set(self, **kw: Any) -> None:
        self._state = replace(self._state, **kw)

    def firmware(self) -> str:
        return self.fw

    def fly(self, items: list[MissionItem], releases_kg: Sequence[float] = ()) -> float:
        if self.fail:
            raise LinkError("upload: refused by the autopilot (MAV_MISSION_ERROR)")
        self.uploads.append(items)
        self.releases.append(list(releases_kg))
        self.set(armed=True, mission_current=0)
        return 1.0

    def pause(self) -> None:
        self.paused = True

    def replace_mission(
        self, items: list[MissionItem], releases_kg: Sequence[float] = (), resume_seq: int = 0
    ) -> float:
        self.uploads.append(items)
        self.releases.append(list(releases_kg))
        self.set(mission_current=resume_seq)
        self.paused = False
        return 1.0

    def return_to_launch(self) -> None:
        self.rtl = True

    def close(self) -> None:
        pass


def _service(tmp_path: Path, vehicle: ScriptedVehicle, **service: Any) -> Service:
    cfg = config_from_dict(
        {"service": {"quiet_s": 0.05, "plan_time_limit_s": 0.2, "method": "greedy", **service}}
    )
    journal = Journal(tmp_path / "j.sqlite3")
    svc = Service(cfg, journal, Clock(1.0), vehicle)
    now = svc.clock.now()
    for i, f in enumerate(FIELDS):
        fields = {k: v for k, v in f.items() if k not in ("deadline_in", "app")}
        fields["deadline"] = now + f["deadline_in"]
        fields["service_s"] = 0.0
        fields["ref"] = f"r{i}"
        journal.add_request(f["app"], fields, now=now, idem_key=None, max_waiting=10)
    return svc


async def _until(cond: Any, timeout_s: float = 5.0) -> None:
    end = asyncio.get_running_loop().time() + timeout_s
    while not cond():
        if asyncio.get_running_loop().time() > end:
            raise AssertionError("condition not reached")
        await asyncio.sleep(0.01)


def _by_ref(svc: Service) -> dict[str, dict[str, Any]]:
    return {r["ref"]: r for r in svc.journal.requests()}


def test_flight_is_tracked_by_mission_current(tmp_path: Path) -> None:
    vehicle = ScriptedVehicle()
    svc = _service(tmp_path, vehicle)

    async def scenario() -> None:
        loop = asyncio.create_task(svc.run())
        await _until(lambda: all(r["status"] == "planned" for r in svc.journal.requests()))
        result = await svc.dispatch()
        assert result["stops"] == 3
        items = vehicle.uploads[0]
        assert [it.seq for it in items] == list(range(len(items)))
        flight = svc.flight
        assert flight is not None
        nav = [it.seq for it in items if it.command == MAV_CMD_NAV_WAYPOINT]
        # one NAV_WAYPOINT per stop, then the one at the depot that begins the return
        assert [s.seq for s in flight.stops] == nav[:-1]
        # what is loaded: drops positive, the pickup negative, in flight order
        by_id = {r["id"]: r for r in svc.journal.requests()}
        assert vehicle.releases[0] == [by_id[s.request_id]["payload_kg"] for s in flight.stops]
        assert all(r["status"] == "in_flight" for r in svc.journal.requests())
        first, second = flight.stops[0], flight.stops[1]
        vehicle.set(mission_current=first.seq)  # at the first stop: not yet done
        await asyncio.sleep(0.15)
        assert by_id[first.request_id]["status"] == "in_flight"
        assert svc.journal.request(first.request_id)["status"] == "in_flight"  # type: ignore[index]
        vehicle.set(mission_current=first.seq + 1, charge=0.97)
        await _until(lambda: svc.journal.request(first.request_id)["status"] == "delivered")  # type: ignore[index]
        assert svc.journal.request(second.request_id)["status"] == "in_flight"  # type: ignore[index]
        vehicle.set(mission_current=len(items))
        await _until(lambda: all(r["status"] == "delivered" for r in svc.journal.requests()))
        vehicle.set(armed=False)
        await _until(lambda: svc.flight is None)
        svc.stop()
        await loop

    asyncio.run(scenario())
    rows = _by_ref(svc)
    # every met flag agrees with the recorded arrival (the moment the vehicle moved past the
    # stop's waypoint, which holds 0 s: the hover comes after the release)
    for r in rows.values():
        assert r["met"] == int(r["arrived_at"] <= r["deadline"] + 1e-6)
        assert r["arrived_at"] == pytest.approx(r["updated"])
    kinds = [e["kind"] for e in svc.journal.events()]
    assert kinds.count("delivered") == 3 and kinds[-1] == "landed"
    assert "energy_drift" not in kinds
    sortie = svc.journal.sortie(1)
    assert sortie is not None and sortie["status"] == "done"


def test_energy_drift_replans_the_remainder(tmp_path: Path) -> None:
    vehicle = ScriptedVehicle()
    svc = _service(tmp_path, vehicle, energy_margin_wh=1.0)

    async def scenario() -> None:
        loop = asyncio.create_task(svc.run())
        await _until(lambda: all(r["status"] == "planned" for r in svc.journal.requests()))
        await svc.dispatch()
        assert svc.flight is not None
        stop = svc.flight.stops[0]
        # the battery says 10 % went on the first leg, far more than planned
        vehicle.set(mission_current=stop.seq + 1, charge=0.9, lat=52.2003, lon=0.1150)
        await _until(lambda: any(e["kind"] == "replan" for e in svc.journal.events()))
        flight = svc.flight
        assert flight is not None
        # the remainder: the two stops not yet reached, numbered afresh, no take-off
        items = vehicle.uploads[-1]
        assert len(vehicle.uploads) == 2
        assert [it.seq for it in items] == list(range(len(items)))
        assert items[0].current == 1 and all(it.command != 22 for it in items)
        ahead = [s for s in flight.stops if not s.done]
        assert {s.request_id for s in ahead} == {s.request_id for s in flight.stops[1:]} - {
            stop.request_id
        }
        assert len(ahead) == 2
        for s in ahead:
            assert items[s.seq].command == MAV_CMD_NAV_WAYPOINT
        # the drift check compares energy since take-off: the remainder starts from 4 Wh used
        assert all(s.energy_wh > 4.0 for s in ahead)
        svc.stop()
        await loop

    asyncio.run(scenario())
    events = svc.journal.events()
    drift = [e for e in events if e["kind"] == "energy_drift"]
    assert drift and drift[0]["detail"]["used_wh"] > drift[0]["detail"]["planned_wh"] + 1.0
    replan = next(e for e in events if e["kind"] == "replan")
    assert replan["detail"]["why"].startswith("energy drift")
    assert replan["detail"]["energy_left_wh"] == pytest.approx(0.9 * svc.config.drone.battery_wh)
    rows = svc.journal.requests()
    assert sum(r["status"] == "delivered" for r in rows) == 1
    assert sum(r["status"] == "in_flight" for r in rows) == 2


def test_a_replan_that_cannot_keep_the_reserve_goes_home(tmp_path: Path) -> None:
    vehicle = ScriptedVehicle()
    svc = _service(tmp_path, vehicle, energy_margin_wh=1.0)
    reserve = svc.config.drone.reserve_wh
    battery = svc.config.drone.battery_wh

    async def scenario() -> None:
        loop = asyncio.create_task(svc.run())
        await _until(lambda: all(r["status"] == "planned" for r in svc.journal.requests()))
        await svc.dispatch()
        assert svc.flight is not None
        stop = svc.flight.stops[0]
        # a failing battery: below the reserve after the first stop
        vehicle.set(mission_current=stop.seq + 1, charge=0.9 * reserve / battery, lat=52.2003)
        await _until(lambda: any(e["kind"] == "return_home" for e in svc.journal.events()))
        svc.stop()
        await loop

    asyncio.run(scenario())
    home = vehicle.uploads[-1]
    assert [it.command for it in home] == [178, MAV_CMD_NAV_WAYPOINT, 21]  # speed, depot, land
    assert home[1].x == round(52.19826 * 1e7)
    event = next(e for e in svc.journal.events() if e["kind"] == "return_home")
    assert "reserve" in event["detail"]["reason"] and event["detail"]["how"] == "mission"
    rows = svc.journal.requests()
    assert sum(r["status"] == "delivered" for r in rows) == 1
    back = [r for r in rows if r["status"] != "delivered"]
    assert len(back) == 2
    assert all(r["status"] == "deferred" and "reserve" in r["reason"] for r in back)


def test_a_planner_error_is_recorded_answered_and_survived(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from uavplan.formats import FormatError
    from uavplan.service import dispatch

    vehicle = ScriptedVehicle()
    svc = _service(tmp_path, vehicle)

    def broken(*_: Any, **__: Any) -> list[MissionItem]:
        raise FormatError("payload_bays: bay 'b1' holds one parcel")

    async def scenario() -> None:
        loop = asyncio.create_task(svc.run())
        await _until(lambda: all(r["status"] == "planned" for r in svc.journal.requests()))
        monkeypatch.setattr(dispatch, "upload_items", broken)
        with pytest.raises(DispatchError) as err:
            await svc.dispatch(timeout_s=10)
        assert err.value.status == 500
        assert "FormatError" in str(err.value) and "payload_bays" in str(err.value)
        assert not loop.done()  # the loop lives on
        monkeypatch.undo()
        result = await svc.dispatch(timeout_s=10)
        assert result["stops"] == 3
        svc.stop()
        await loop

    asyncio.run(scenario())
    errors = [e for e in svc.journal.events() if e["kind"] == "planner_error"]
    assert len(errors) == 1 and errors[0]["detail"]["error"].startswith("FormatError")
    assert vehicle.uploads and svc.journal.sortie(1)["status"] == "failed"  # type: ignore[index]


def test_failed_upload_leaves_nothing_in_flight(tmp_path: Path) -> None:
    vehicle = ScriptedVehicle(fail=True)
    svc = _service(tmp_path, vehicle)

    async def scenario() -> None:
        loop = asyncio.create_task(svc.run())
        await _until(lambda: all(r["status"] == "planned" for r in svc.journal.requests()))
        with pytest.raises(DispatchError) as err:
            await svc.dispatch()
        assert err.value.status == 502
        svc.stop()
        await loop

    asyncio.run(scenario())
    assert svc.flight is None
    rows = svc.journal.requests()
    assert all(r["status"] == "queued" for r in rows)
    assert all("upload" in r["reason"] for r in rows)
    assert svc.journal.sortie(1)["status"] == "failed"  # type: ignore[index]


def test_ardupilot_home_item_is_not_a_stop() -> None:
    cfg = config_from_dict({"service": {"method": "greedy"}})
    now = 1_800_000_000.0
    rows = [
        {
            **{k: v for k, v in f.items() if k not in ("deadline_in",)},
            "id": f"r{i}",
            "deadline": now + f["deadline_in"],
            "service_s": 0.0,
            "created": now,
        }
        for i, f in enumerate(FIELDS)
    ]
    sp = plan_sortie(rows, cfg, StartState(now, 1.0))
    assert sp.plan is not None
    for fw in ("px4", "ardupilot"):
        items = upload_items(sp.plan, cfg.autopilot.mission_options(fw))
        stops = stops_of(sp, items, 2.0)
        assert [s.request_id for s in stops] == list(sp.plan.order)
        for s in stops:
            assert items[s.seq].command == MAV_CMD_NAV_WAYPOINT and items[s.seq].frame != 0
        # take-off, speed change, then the first waypoint (after home on ArduPilot)
        assert stops[0].seq == (3 if fw == "ardupilot" else 2)
        energies = [s.energy_wh for s in stops]
        assert energies == sorted(energies) and energies[-1] < sp.plan.energy_wh


def test_restart_recovers_planned_and_flying_requests(tmp_path: Path) -> None:
    j = Journal(tmp_path / "j.sqlite3")
    now = 1000.0
    ids = []
    for i in range(3):
        row, _ = j.add_request(
            "a",
            {"lat": 1, "lon": 2, "payload_kg": 0.1, "deadline": 2000, "service_s": 0},
            now=now,
            idem_key=f"k{i}",
            max_waiting=10,
        )
        ids.append(row["id"])
    j.update_requests([ids[0]], now, status="planned", sortie=1, predicted_arrival=1500)
    j.update_requests([ids[1]], now, status="in_flight", sortie=1)
    j.close()
    j = Journal(tmp_path / "j.sqlite3")
    assert j.recover(now + 1) == 2
    got = {r["id"]: r for r in j.requests()}
    assert got[ids[0]]["status"] == "queued" and got[ids[0]]["predicted_arrival"] is None
    assert got[ids[1]]["status"] == "failed" and "restarted" in got[ids[1]]["reason"]
    assert got[ids[2]]["status"] == "queued"


def test_a_cancel_is_never_overwritten_by_the_planner(tmp_path: Path) -> None:
    j = Journal(tmp_path / "j.sqlite3")
    row, _ = j.add_request(
        "a",
        {"lat": 1, "lon": 2, "payload_kg": 0.1, "deadline": 2000, "service_s": 0},
        now=1.0,
        idem_key=None,
        max_waiting=10,
    )
    j.cancel("a", row["id"], 2.0)
    # a plan computed before the cancel arrives later: it must not resurrect the request
    j.update_each([(row["id"], {"status": "planned", "sortie": 3})], 3.0, only_if=("queued",))
    got = j.request(row["id"])
    assert got is not None and got["status"] == "cancelled" and got["sortie"] is None
    assert j.cancel("b", row["id"], 4.0) is None  # another application's: not found


def test_cancelling_every_stop_left_flies_home(tmp_path: Path) -> None:
    vehicle = ScriptedVehicle()
    svc = _service(tmp_path, vehicle)
    cancelled: list[str] = []

    async def scenario() -> None:
        loop = asyncio.create_task(svc.run())
        await _until(lambda: all(r["status"] == "planned" for r in svc.journal.requests()))
        await svc.dispatch()
        flight = svc.flight
        assert flight is not None
        last = flight.stops[-1]
        cancelled.append(last.request_id)
        vehicle.set(mission_current=last.seq - 1, lat=52.2003, lon=0.1150)
        await _until(lambda: sum(s.done for s in flight.stops) == 2)
        row = svc.journal.request(last.request_id)
        assert row is not None
        svc.journal.cancel(row["app"], last.request_id, svc.clock.now())
        svc.cancelled(row)
        await _until(lambda: any(e["kind"] == "return_home" for e in svc.journal.events()))
        svc.stop()
        await loop

    asyncio.run(scenario())
    home = vehicle.uploads[-1]
    assert [it.command for it in home] == [178, MAV_CMD_NAV_WAYPOINT, 21]
    event = next(e for e in svc.journal.events() if e["kind"] == "return_home")
    assert "cancelled" in event["detail"]["reason"]
    by_id = {r["id"]: r for r in svc.journal.requests()}
    assert sum(r["status"] == "delivered" for r in by_id.values()) == 2
    assert by_id[cancelled[0]]["status"] == "cancelled"
    assert by_id[cancelled[0]]["arrived_at"] is None
