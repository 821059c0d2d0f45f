"""The planner loop: the paper's Algorithm 1 as a long-running task.

1. The drone's profile and power model are loaded once, with the config.
2. The loop blocks on the intake until a batch closes: ``quiet_s`` (wall seconds) without a new
   request or cancellation, or an operator's dispatch.
3. It reads the battery and position from the vehicle.
4.-5. It chooses the load and plans it (:func:`uavplan.service.sortie.plan_sortie`), and tells
   every application its predicted arrivals (status ``planned``) or why it waits (``deferred``).
6. On dispatch it plans again from the time of take-off, uploads the mission (the
   ``MISSION_ITEM_INT`` list of ``uavplan export --format mavlink``) and starts it only once the
   upload was acknowledged whole.
7. It follows ``MISSION_CURRENT``, maps sequence numbers back to requests and records each
   delivery's time and whether its deadline was met.

Replanning happens between sorties: what one sortie did not take is planned for the next. A
request that arrives in flight waits for the next sortie (in-flight replanning needs the
planning core's start state; see ``docs/service.md``).
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from uavplan.formats.mavlink_items import MAV_CMD_NAV_WAYPOINT, MissionItem, upload_items
from uavplan.service.clock import Clock, iso
from uavplan.service.config import Config
from uavplan.service.journal import WAITING, Intake, Journal
from uavplan.service.sortie import (
    InFlightReplanUnsupported,
    SortiePlan,
    StartState,
    plan_sortie,
)
from uavplan.service.tokens import TokenBook


@dataclass
class VehicleState:
    """The latest telemetry. Units: degrees, m, V, A, Wh; ``charge`` is a fraction 0..1."""

    connected: bool = False
    firmware: str | None = None
    lat: float | None = None
    lon: float | None = None
    alt_m: float | None = None
    charge: float | None = None
    voltage_v: float | None = None
    current_a: float | None = None
    energy_used_wh: float | None = None
    mission_current: int | None = None
    armed: bool = False
    mode: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return dict(self.__dict__)


class LinkError(RuntimeError):
    """The vehicle link failed (upload refused or timed out, command denied, no vehicle)."""


class Vehicle(Protocol):
    """What the planner needs from an autopilot link."""

    def state(self) -> VehicleState:
        """A copy of the latest telemetry."""
        ...

    def firmware(self) -> str:
        """Mission conventions to use: ``ardupilot`` (item 0 home) or ``px4`` (no home)."""
        ...

    def fly(self, items: list[MissionItem], releases_kg: Sequence[float] = ()) -> float:
        """Upload ``items`` (acknowledged whole, or :class:`LinkError`) and start the mission.
        ``releases_kg``: the parcel mass dropped (+) or picked up (-) at each stop, in order.
        Blocking; returns the upload time (ms)."""
        ...

    def close(self) -> None:
        """Stop the link."""
        ...


class DispatchError(Exception):
    """A dispatch that cannot happen; ``status`` is the HTTP status to answer with."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


@dataclass
class Stop:
    """One request's stop on a flying sortie: its waypoint's mission sequence number."""

    request_id: str
    app: str
    seq: int
    hold_s: float
    deadline: float
    predicted: float
    lat: float
    lon: float
    payload_kg: float = 0.0
    energy_wh: float = 0.0
    """Planned energy (Wh) used from take-off until leaving this stop."""
    done: bool = False


@dataclass
class Flight:
    """The sortie in the air."""

    sortie: int
    stops: list[Stop]
    total_items: int
    departure: float
    charge0: float | None = None
    energy0_wh: float | None = None
    seen_armed: bool = False
    started_mono: float = field(default_factory=time.monotonic)

    def energy_used_wh(self, vs: VehicleState, battery_wh: float) -> float | None:
        """Energy (Wh) used since take-off as the vehicle reports it (energy counter, else
        the change of charge), or None without a reading."""
        if vs.energy_used_wh is not None and self.energy0_wh is not None:
            return vs.energy_used_wh - self.energy0_wh
        if vs.charge is not None and self.charge0 is not None:
            return (self.charge0 - vs.charge) * battery_wh
        return None


def stops_of(sp: SortiePlan, items: list[MissionItem], min_hold_s: float) -> list[Stop]:
    """Map each planned stop to the sequence number of its NAV_WAYPOINT item.

    The mission visits the plan's stops in order, one NAV_WAYPOINT each, then flies home to
    a NAV_WAYPOINT at the depot and lands (take-off is not a NAV_WAYPOINT; ArduPilot's home
    item 0 is skipped).
    """
    assert sp.plan is not None
    rows = {r["id"]: r for r in sp.loaded}
    # one NAV_WAYPOINT per stop, in order; the last one, at the depot, begins the return
    nav = [it.seq for it in items if it.command == MAV_CMD_NAV_WAYPOINT and it.frame != 0]
    nav = nav[: len(sp.plan.stops)]
    # the hold of the waypoint itself (0: the hover after the release is a NAV_LOITER_TIME)
    hold_at = {it.seq: float(it.param1) for it in items}
    predicted = sp.predicted_arrivals()
    cumulative: dict[str, float] = {}
    used = 0.0
    for leg in sp.plan.legs:
        used += leg.energy_wh + leg.hover_energy_wh
        cumulative[leg.to_id] = used
    out = []
    for stop, seq in zip(sp.plan.stops, nav, strict=True):
        r = rows[stop.id]
        out.append(
            Stop(
                request_id=stop.id,
                app=stop.app,
                seq=seq,
                hold_s=hold_at[seq],
                deadline=float(r["deadline"]),
                predicted=predicted[stop.id],
                lat=float(r["lat"]),
                lon=float(r["lon"]),
                payload_kg=stop.payload_kg,
                energy_wh=cumulative[stop.id],
            )
        )
    return out


class Service:
    """The planning service: journal, tokens, clock, vehicle and the loop that joins them."""

    def __init__(
        self,
        config: Config,
        journal: Journal,
        clock: Clock,
        vehicle: Vehicle | None = None,
    ) -> None:
        self.config = config
        self.journal = journal
        self.intake = Intake(journal)
        self.clock = clock
        self.tokens = TokenBook(config.apps)
        self.vehicle = vehicle
        self.last_latency_ms: float | None = None
        self.last_upload_ms: float | None = None
        self.preview: SortiePlan | None = None
        self.preview_sortie: int | None = None
        self.flight: Flight | None = None
        self._changed_mono: float | None = time.monotonic()  # plan what the journal holds
        self._loop: asyncio.AbstractEventLoop | None = None
        self._wake: asyncio.Event | None = None
        self._waiters: list[asyncio.Future[dict[str, Any]]] = []
        self._stopping = False
        self.journal.recover(clock.now())

    # -- called by the API (from worker threads) ----------------------------------------

    def _poke(self) -> None:
        self._changed_mono = time.monotonic()
        if self._loop is not None and self._wake is not None:
            self._loop.call_soon_threadsafe(self._wake.set)

    def submitted(self, row: dict[str, Any]) -> None:
        """A new request is in the journal: the open batch stays open ``quiet_s`` more."""
        self._poke()

    def cancelled(self, row: dict[str, Any]) -> None:
        """A request was cancelled: plan again."""
        self._poke()

    async def dispatch(self, timeout_s: float = 30.0) -> dict[str, Any]:
        """Close the batch, plan from now, upload and start. Returns the sortie's summary."""
        if self.vehicle is None:
            raise DispatchError(503, "vehicle: no autopilot link")
        if self.flight is not None:
            raise DispatchError(409, f"dispatch: sortie {self.flight.sortie} is flying")
        if self._loop is None or self._wake is None:
            raise DispatchError(503, "planner: not running")
        fut: asyncio.Future[dict[str, Any]] = self._loop.create_future()
        self._waiters.append(fut)
        self._wake.set()
        try:
            return await asyncio.wait_for(asyncio.shield(fut), timeout_s)
        except asyncio.TimeoutError:
            raise DispatchError(504, "dispatch: no answer from the planner in time") from None

    # -- views ------------------------------------------------------------------------

    def status(self) -> dict[str, Any]:
        """Mission state, position, battery, last planning latency, queue length."""
        vs = self.vehicle.state() if self.vehicle is not None else VehicleState()
        queued = len(self.journal.requests(statuses=WAITING))
        mission = "in_flight" if self.flight else ("planned" if self.preview_sortie else "idle")
        return {
            "time": iso(self.clock.now()),
            "mission": mission,
            "sortie": self.flight.sortie if self.flight else self.preview_sortie,
            "vehicle": vs.to_dict(),
            "last_planning_latency_ms": self.last_latency_ms,
            "last_upload_ms": self.last_upload_ms,
            "queue_length": queued,
            "clock_speedup": self.clock.speedup,
        }

    def plan_view(self, app: str | None) -> dict[str, Any]:
        """The current sortie (flying, else planned); only ``app``'s stops unless None."""
        lat, lon = self.config.depot
        out: dict[str, Any] = {"depot": {"lat": lat, "lon": lon}, "stops": []}
        if self.flight is not None:
            f = self.flight
            out.update(sortie=f.sortie, status="in_flight", departure=iso(f.departure))
            stops = [
                {
                    "id": s.request_id,
                    "app": s.app,
                    "lat": s.lat,
                    "lon": s.lon,
                    "seq": s.seq,
                    "predicted_arrival": iso(s.predicted),
                    "deadline": iso(s.deadline),
                    "done": s.done,
                }
                for s in f.stops
            ]
        elif self.preview is not None and self.preview.plan is not None:
            sp = self.preview
            plan = self.preview.plan
            rows = {r["id"]: r for r in sp.loaded}
            pred = sp.predicted_arrivals()
            out.update(sortie=self.preview_sortie, status="planned", departure=iso(sp.start.time_s))
            stops = [
                {
                    "id": s.id,
                    "app": s.app,
                    "lat": rows[s.id]["lat"],
                    "lon": rows[s.id]["lon"],
                    "predicted_arrival": iso(pred[s.id]),
                    "deadline": iso(float(rows[s.id]["deadline"])),
                    "met_predicted": s.met,
                    "done": False,
                }
                for s in plan.stops
            ]
            if app is None:
                out["energy_wh"] = plan.energy_wh
                out["duration_s"] = plan.duration_s
        else:
            out.update(sortie=None, status="none")
            stops = []
        out["stops"] = [s for s in stops if app is None or s["app"] == app]
        return out

    # -- the loop -----------------------------------------------------------------------

    def stop(self) -> None:
        """Ask the loop to end."""
        self._stopping = True
        if self._loop is not None and self._wake is not None:
            self._loop.call_soon_threadsafe(self._wake.set)

    async def run(self) -> None:
        """The loop; returns after :meth:`stop`."""
        self._loop = asyncio.get_running_loop()
        self._wake = asyncio.Event()
        while not self._stopping:
            try:
                await asyncio.wait_for(self._wake.wait(), 0.05)
            except asyncio.TimeoutError:
                pass
            self._wake.clear()
            if self._stopping:
                break
            if self.flight is not None:
                if self._changed_mono is not None:
                    self._changed_mono = None
                    self._replan_in_flight()
                if self.flight is not None:
                    self._track()
                for fut in self._waiters:
                    if not fut.done():
                        fut.set_exception(
                            DispatchError(409, f"dispatch: sortie {self.flight.sortie} is flying")
                        )
                self._waiters.clear()
                continue
            if self._waiters:
                await self._dispatch()
                continue
            changed = self._changed_mono
            if changed is not None and time.monotonic() - changed >= self.config.service.quiet_s:
                self._changed_mono = None
                await self._plan_preview()
        for fut in self._waiters:
            if not fut.done():
                fut.set_exception(DispatchError(503, "planner: stopping"))

    def _start_state(self) -> StartState:
        vs = self.vehicle.state() if self.vehicle is not None else VehicleState()
        charge = vs.charge if vs.charge is not None and math.isfinite(vs.charge) else 1.0
        return StartState(time_s=self.clock.now(), charge=charge)

    async def _plan(self) -> SortiePlan:
        rows = self.journal.requests(statuses=WAITING)
        start = self._start_state()
        sp = await asyncio.to_thread(plan_sortie, rows, self.config, start)
        self.last_latency_ms = sp.latency_ms
        now = self.clock.now()
        if sp.plan is not None:
            if self.preview_sortie is None:
                self.preview_sortie = self.journal.new_sortie(now)
            self.journal.update_sortie(
                self.preview_sortie,
                latency_ms=sp.latency_ms,
                plan={
                    "order": list(sp.plan.order),
                    "speeds_ms": list(sp.plan.speeds_ms),
                    "energy_wh": sp.plan.energy_wh,
                    "duration_s": sp.plan.duration_s,
                    "method": sp.plan.method,
                },
            )
        pred = sp.predicted_arrivals()
        updates: list[tuple[str, dict[str, Any]]] = [
            (
                r["id"],
                {
                    "status": "planned",
                    "sortie": self.preview_sortie,
                    "predicted_arrival": pred[r["id"]],
                    "reason": None,
                },
            )
            for r in sp.loaded
        ]
        updates += [
            (
                r["id"],
                {"status": "deferred", "sortie": None, "predicted_arrival": None, "reason": why},
            )
            for r, why in sp.deferred
        ]
        self.journal.update_each(updates, now, only_if=WAITING)
        self.journal.event(
            now,
            "plan",
            sortie=self.preview_sortie,
            loaded=len(sp.loaded),
            deferred=len(sp.deferred),
            latency_ms=round(sp.latency_ms, 3),
        )
        self.preview = sp
        return sp

    async def _plan_preview(self) -> None:
        rows = self.journal.requests(statuses=WAITING)
        if not rows:
            self.preview = None
            return
        await self._plan()

    async def _dispatch(self) -> None:
        waiters, self._waiters = self._waiters, []

        def answer(result: dict[str, Any] | DispatchError) -> None:
            for fut in waiters:
                if fut.done():
                    continue
                if isinstance(result, DispatchError):
                    fut.set_exception(result)
                else:
                    fut.set_result(result)

        assert self.vehicle is not None
        self._changed_mono = None
        sp = await self._plan()
        if sp.plan is None or self.preview_sortie is None:
            answer(DispatchError(409, "dispatch: no request can be flown now"))
            return
        sid = self.preview_sortie
        firmware = await asyncio.to_thread(self.vehicle.firmware)
        options = self.config.autopilot.mission_options(firmware)
        items = upload_items(sp.plan, options)
        stops = stops_of(sp, items, options.min_hold_s)
        now = self.clock.now()
        self.journal.update_sortie(
            sid,
            status="uploading",
            stops=[{"id": s.request_id, "seq": s.seq} for s in stops],
        )
        self.journal.event(now, "upload", sortie=sid, items=len(items), firmware=firmware)
        try:
            releases = [s.payload_kg for s in sp.plan.stops]
            upload_ms = await asyncio.to_thread(self.vehicle.fly, items, releases)
        except LinkError as exc:
            now = self.clock.now()
            self.journal.update_sortie(sid, status="failed", finished=now)
            self.journal.update_requests(
                [r["id"] for r in sp.loaded],
                now,
                only_if=WAITING,
                status="queued",
                sortie=None,
                predicted_arrival=None,
                reason=f"the upload of sortie {sid} failed ({exc}); waiting for a new dispatch",
            )
            self.journal.event(now, "upload_failed", sortie=sid, error=str(exc))
            self.preview, self.preview_sortie = None, None
            answer(DispatchError(502, f"vehicle: {exc}"))
            return
        now = self.clock.now()
        self.last_upload_ms = upload_ms
        self.journal.update_sortie(sid, status="in_flight", departure=now)
        # predictions from the real take-off time (planning and upload took time too)
        arrive = {st.id: st.arrive_s for st in sp.plan.stops}
        for stop in stops:
            stop.predicted = now + arrive[stop.request_id]
        self.journal.update_each(
            [
                (
                    stop.request_id,
                    {"status": "in_flight", "sortie": sid, "predicted_arrival": stop.predicted},
                )
                for stop in stops
            ],
            now,
            only_if=WAITING,
        )
        self.journal.event(now, "takeoff", sortie=sid, upload_ms=round(upload_ms, 3))
        vs0 = self.vehicle.state()
        self.flight = Flight(
            sortie=sid,
            stops=stops,
            total_items=len(items),
            departure=now,
            charge0=vs0.charge,
            energy0_wh=vs0.energy_used_wh,
        )
        self.preview, self.preview_sortie = None, None
        answer(
            {
                "sortie": sid,
                "status": "in_flight",
                "stops": len(stops),
                "items": len(items),
                "firmware": firmware,
                "upload_ms": upload_ms,
                "planning_latency_ms": sp.latency_ms,
                "deferred": len(sp.deferred),
            }
        )

    def _replan_in_flight(self) -> None:
        """A request arrived or was cancelled during the flight, or the energy used drifted
        from the plan: plan the remainder from where the drone is, with what is on board and
        the energy left.

        This is the one place an in-flight replan happens. It asks
        :func:`~uavplan.service.sortie.plan_sortie` for a plan from the current start state;
        the planning core cannot plan from a start other than the depot yet, so today the
        refusal is recorded and the new requests wait for the next sortie (the uploaded
        mission flies on unchanged)."""
        f = self.flight
        assert f is not None
        vs = self.vehicle.state() if self.vehicle is not None else VehicleState()
        position = (vs.lat, vs.lon) if vs.lat is not None and vs.lon is not None else None
        on_board = tuple(s.request_id for s in f.stops if not s.done and s.payload_kg > 0)
        charge = vs.charge if vs.charge is not None else 1.0
        start = StartState(
            time_s=self.clock.now(), charge=charge, position=position, on_board=on_board
        )
        waiting = self.journal.requests(statuses=WAITING)
        try:
            plan_sortie(waiting, self.config, start)
        except InFlightReplanUnsupported as exc:
            self.journal.event(
                self.clock.now(),
                "replan_skipped",
                sortie=f.sortie,
                reason=f"{exc}; new requests wait for the next sortie",
                waiting=len(waiting),
            )

    def _check_energy(self, stop: Stop, vs: VehicleState) -> None:
        """Replan when the energy used so far exceeds the plan's by more than the margin."""
        f = self.flight
        assert f is not None
        used = f.energy_used_wh(vs, self.config.drone.battery_wh)
        if used is None:
            return
        drift = used - stop.energy_wh
        if drift > self.config.service.energy_margin_wh:
            self.journal.event(
                self.clock.now(),
                "energy_drift",
                sortie=f.sortie,
                request=stop.request_id,
                used_wh=round(used, 3),
                planned_wh=round(stop.energy_wh, 3),
            )
            self._replan_in_flight()

    def _track(self) -> None:
        f = self.flight
        assert f is not None and self.vehicle is not None
        vs = self.vehicle.state()
        now = self.clock.now()
        if vs.armed:
            f.seen_armed = True
        cur = vs.mission_current
        landed = f.seen_armed and not vs.armed
        if cur is not None or landed:
            for s in f.stops:
                passed = landed or (cur is not None and cur > s.seq)
                if s.done or not passed:
                    continue
                s.done = True
                row = self.journal.request(s.request_id)
                if row is None or row["status"] != "in_flight":
                    continue
                if landed and not (cur is not None and cur > s.seq):
                    self.journal.update_requests(
                        [s.request_id],
                        now,
                        only_if=("in_flight",),
                        status="failed",
                        reason="the sortie ended before this stop was reached",
                    )
                    continue
                arrived = now - s.hold_s
                met = arrived <= s.deadline + 1e-6
                self.journal.update_requests(
                    [s.request_id],
                    now,
                    only_if=("in_flight",),
                    status="delivered",
                    arrived_at=arrived,
                    met=int(met),
                )
                self.journal.event(
                    now, "delivered", request=s.request_id, app=s.app, seq=s.seq, met=met
                )
                self._check_energy(s, vs)
        if landed or time.monotonic() - f.started_mono > 3600:
            self.journal.update_sortie(f.sortie, status="done", finished=now)
            self.journal.event(now, "landed", sortie=f.sortie)
            self.flight = None
            self._changed_mono = time.monotonic()
