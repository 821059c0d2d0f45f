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

8. In flight it plans the remainder again from where the drone is (position, clock, parcels
   on board, energy left) when a request arrives that this flight can still serve (a pickup
   or a zero-payload visit), when a request is cancelled, or when the energy used drifts from
   the plan by more than ``energy_margin_wh``; it keeps what was delivered and replaces the
   mission with the safe sequence (pause -> upload -> set the current item -> resume). A
   replan that cannot keep the reserve sends the drone straight home and says so.

What one sortie did not take is planned for the next. Any exception inside the loop is
recorded as a ``planner_error`` event, fails a waiting dispatch with its name, and the loop
goes on.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from uavplan.formats.mavlink_items import MAV_CMD_NAV_WAYPOINT, MissionItem, upload_items
from uavplan.service.clock import Clock, iso
from uavplan.service.config import Config
from uavplan.service.journal import WAITING, Intake, Journal
from uavplan.service.remainder import first_resume_seq, home_items, remainder_items
from uavplan.service.sortie import (
    CannotKeepReserve,
    SortiePlan,
    StartState,
    plan_sortie,
)
from uavplan.service.tokens import TokenBook

log = logging.getLogger("uavplan.service.planner")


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

    def pause(self) -> None:
        """Hold position (ArduPilot LOITER, PX4 AUTO.LOITER); :class:`LinkError` if refused."""
        ...

    def replace_mission(
        self, items: list[MissionItem], releases_kg: Sequence[float] = (), resume_seq: int = 0
    ) -> float:
        """In flight: pause -> upload ``items`` whole -> make ``resume_seq`` current ->
        resume (:class:`LinkError` on any failure). Blocking; returns the time taken (ms)."""
        ...

    def return_to_launch(self) -> None:
        """Command the firmware's return home (:class:`LinkError` if refused)."""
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
    bays: dict[str, str] = field(default_factory=dict)
    """Request id -> the payload bay its parcel was loaded in."""
    carried_kg: float = 0.0
    """Mass on board (kg) that no stop of the mission drops: pickups collected, parcels of
    cancelled or given-up deliveries."""
    replans: int = 0
    going_home: bool = False
    dropped: int = 0
    """Stops taken out of the mission (cancelled) since the last replan."""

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
        self._replan_why: str | None = None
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
        """The loop; returns after :meth:`stop`. An exception in one step is recorded
        (``planner_error``), answers a waiting dispatch with its name (HTTP 500) and the loop
        goes on."""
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
            try:
                await self._step()
            except Exception as exc:  # never silent, never the end of the loop
                self._planner_error(exc)
        for fut in self._waiters:
            if not fut.done():
                fut.set_exception(DispatchError(503, "planner: stopping"))

    def _planner_error(self, exc: Exception, waiters: Sequence[asyncio.Future[Any]] = ()) -> None:
        what = f"{type(exc).__name__}: {exc}"
        log.error("planner: %s", what, exc_info=exc)
        with contextlib.suppress(Exception):
            self.journal.event(
                self.clock.now(),
                "planner_error",
                error=what,
                sortie=self.flight.sortie if self.flight else self.preview_sortie,
            )
        for fut in [*waiters, *self._waiters]:
            if not fut.done():
                fut.set_exception(DispatchError(500, f"planner: {what}"))
        self._waiters = [f for f in self._waiters if not f.done()]

    async def _step(self) -> None:
        if self.flight is not None:
            why = self._replan_why
            if self._changed_mono is not None:
                self._changed_mono = None
                why = why or "requests changed"
            if why is not None:
                self._replan_why = None
                await self._replan_in_flight(why)
            if self.flight is not None:
                self._track()
            for fut in self._waiters:
                if not fut.done() and self.flight is not None:
                    fut.set_exception(
                        DispatchError(409, f"dispatch: sortie {self.flight.sortie} is flying")
                    )
            self._waiters = [f for f in self._waiters if not f.done()]
            return
        if self._waiters:
            await self._dispatch()
            return
        changed = self._changed_mono
        if changed is not None and time.monotonic() - changed >= self.config.service.quiet_s:
            self._changed_mono = None
            await self._plan_preview()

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
        try:
            await self._dispatch_to(waiters)
        except Exception as exc:
            if self.preview_sortie is not None and self.flight is None:
                with contextlib.suppress(Exception):
                    self.journal.update_sortie(
                        self.preview_sortie, status="failed", finished=self.clock.now()
                    )
                self.preview, self.preview_sortie = None, None
            self._planner_error(exc, waiters)

    async def _dispatch_to(self, waiters: list[asyncio.Future[dict[str, Any]]]) -> None:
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
        bays = {w.id: w.bay for w in sp.plan.problem.waypoints if w.bay is not None}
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
            bays=bays,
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

    def _energy_left_wh(self, vs: VehicleState) -> tuple[float, float]:
        """(energy used since take-off, energy left) in Wh, from the vehicle's reading."""
        f = self.flight
        assert f is not None
        battery = self.config.drone.battery_wh
        used = f.energy_used_wh(vs, battery)
        if used is None:
            used = 0.0
        if vs.charge is not None and math.isfinite(vs.charge) and vs.energy_used_wh is None:
            return used, battery * vs.charge
        return used, battery * (f.charge0 if f.charge0 is not None else 1.0) - used

    def _in_flight_start(self) -> tuple[StartState, list[dict[str, Any]], float]:
        """The start state of a replan now, the candidate rows (stops still to fly that are
        not cancelled, and waiting requests), and the energy used so far (Wh)."""
        f = self.flight
        assert f is not None and self.vehicle is not None
        vs = self.vehicle.state()
        if vs.lat is None or vs.lon is None:
            raise LinkError("replan: no position from the autopilot")
        used, left = self._energy_left_wh(vs)
        ahead: list[dict[str, Any]] = []
        on_board: list[str] = []
        for s in f.stops:
            if s.done:
                continue
            row = self.journal.request(s.request_id)
            if row is None or row["status"] != "in_flight":
                if s.payload_kg > 0:  # cancelled: its parcel stays on board, comes back
                    f.carried_kg += s.payload_kg
                s.done = True
                f.dropped += 1
                continue
            ahead.append(row)
            if s.payload_kg > 0:
                on_board.append(s.request_id)
        # a waiting delivery's parcel is not on board: it keeps its status for a later sortie
        waiting = [
            r for r in self.journal.requests(statuses=WAITING) if float(r["payload_kg"]) <= 0
        ]
        start = StartState(
            time_s=self.clock.now(),
            charge=left / self.config.drone.battery_wh,
            position=(vs.lat, vs.lon),
            on_board=tuple(on_board),
            energy_wh=left,
            carried_kg=f.carried_kg,
            bays={i: f.bays[i] for i in on_board if i in f.bays},
            ahead=tuple(r["id"] for r in ahead if r["id"] not in on_board),
        )
        return start, ahead + waiting, used

    async def _replan_in_flight(self, why: str) -> None:
        """Plan the remainder from where the drone is (position, clock, parcels on board,
        energy left), keep what was delivered, and replace the mission: pause -> upload ->
        set the current item -> resume. A remainder that cannot keep the reserve sends the
        drone home."""
        f = self.flight
        assert f is not None and self.vehicle is not None
        if f.going_home:
            return
        self._track()
        if self.flight is None:
            return
        start, candidates, used = self._in_flight_start()
        ahead = {s.request_id for s in f.stops if not s.done}
        new = [r for r in candidates if r["id"] not in ahead]
        if f.dropped and not (ahead or new):
            f.dropped = 0
            await self._go_home("every stop left on this sortie was cancelled")
            return
        if (why == "requests changed" and not f.dropped and not new) or not (ahead or new):
            # only deliveries for a later sortie arrived, or the drone is on its way home
            # with nothing this flight can take: the mission flies on
            f.dropped = 0
            return
        f.dropped = 0
        try:
            sp = await asyncio.to_thread(plan_sortie, candidates, self.config, start)
        except CannotKeepReserve as exc:
            await self._go_home(f"{why}; the energy left cannot keep the reserve: {exc}")
            return
        if sp.plan is None:
            await self._go_home(f"{why}; no stop is within reach above the reserve")
            return
        firmware = await asyncio.to_thread(self.vehicle.firmware)
        options = self.config.autopilot.mission_options(firmware)
        items = remainder_items(sp.plan, options)
        # hold position; a stop passed meanwhile is done, and the remainder is planned again
        t0 = time.perf_counter()
        await asyncio.to_thread(self.vehicle.pause)
        before = sum(1 for s in f.stops if s.done)
        self._track()
        if self.flight is None:
            return
        if sum(1 for s in f.stops if s.done) != before:
            start, candidates, used = self._in_flight_start()
            try:
                sp = await asyncio.to_thread(plan_sortie, candidates, self.config, start)
            except CannotKeepReserve as exc:
                await self._go_home(f"{why}; the energy left cannot keep the reserve: {exc}")
                return
            if sp.plan is None:
                await self._go_home(f"{why}; no stop is within reach above the reserve")
                return
            items = remainder_items(sp.plan, options)
        assert sp.plan is not None
        plan = sp.plan
        stops = stops_of(sp, items, options.min_hold_s)
        for st in stops:
            st.energy_wh += used  # the drift check compares energy since take-off
        releases = [st.payload_kg for st in plan.stops]
        try:
            upload_ms = await asyncio.to_thread(
                self.vehicle.replace_mission, items, releases, first_resume_seq(options)
            )
        except LinkError as exc:
            self.journal.event(self.clock.now(), "replan_failed", sortie=f.sortie, error=str(exc))
            await self._go_home(f"the replanned mission could not be uploaded ({exc})")
            return
        total_ms = (time.perf_counter() - t0) * 1e3
        now = self.clock.now()
        self.last_latency_ms = sp.latency_ms
        self.last_upload_ms = upload_ms
        f.replans += 1
        f.stops = [s for s in f.stops if s.done] + stops
        f.total_items = len(items)
        f.bays.update(start.bays)
        for w in plan.problem.waypoints:
            if w.bay is not None:
                f.bays.setdefault(w.id, w.bay)
        f.carried_kg = sp.start.carried_kg
        kept = {s.request_id for s in stops}
        self.journal.update_each(
            [
                (
                    s.request_id,
                    {
                        "status": "in_flight",
                        "sortie": f.sortie,
                        "predicted_arrival": s.predicted,
                        "reason": None,
                    },
                )
                for s in stops
            ]
            + [
                (
                    r["id"],
                    {
                        "status": "deferred",
                        "sortie": None,
                        "predicted_arrival": None,
                        "reason": reason,
                    },
                )
                for r, reason in sp.deferred
                if r["id"] not in kept
            ],
            now,
            only_if=("in_flight", *WAITING),
        )
        self.journal.event(
            now,
            "replan",
            sortie=f.sortie,
            why=why,
            stops=len(stops),
            deferred=len(sp.deferred),
            energy_left_wh=round(start.energy_wh or 0.0, 3),
            latency_ms=round(sp.latency_ms, 3),
            upload_ms=round(upload_ms, 3),
            total_ms=round(total_ms, 3),
        )

    async def _go_home(self, reason: str) -> None:
        """Fly straight home now: every stop not yet flown is given up (its parcel comes
        back); upload a return-to-depot remainder, or command RTL if that fails."""
        f = self.flight
        assert f is not None and self.vehicle is not None
        f.going_home = True
        now = self.clock.now()
        left = [s for s in f.stops if not s.done]
        for s in left:
            s.done = True
            if s.payload_kg > 0:
                f.carried_kg += s.payload_kg
        self.journal.update_requests(
            [s.request_id for s in left],
            now,
            only_if=("in_flight",),
            status="deferred",
            sortie=None,
            predicted_arrival=None,
            reason=f"returned: the drone flew home to keep its reserve ({reason})",
        )
        drone = self.config.drone
        mass = drone.empty_mass_kg + f.carried_kg  # everything left on board comes back
        speed = min(
            (float(v) for v in drone.speed_levels_ms),
            key=lambda v: float(drone.power.power_w(mass, v)) / v,
        )
        how = "mission"
        try:
            firmware = await asyncio.to_thread(self.vehicle.firmware)
            options = self.config.autopilot.mission_options(firmware)
            items = home_items(self.config, options, speed)
            await asyncio.to_thread(
                self.vehicle.replace_mission, items, [], first_resume_seq(options)
            )
            f.total_items = len(items)
        except LinkError:
            how = "rtl"
            await asyncio.to_thread(self.vehicle.return_to_launch)
        self.journal.event(now, "return_home", sortie=f.sortie, reason=reason, how=how)

    def _check_energy(self, stop: Stop, vs: VehicleState) -> None:
        """Ask for a replan when the energy used so far exceeds the plan's by more than the
        margin."""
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
            self._replan_why = f"energy drift: {used:.2f} Wh used, {stop.energy_wh:.2f} Wh planned"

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
                if s.payload_kg < 0:
                    f.carried_kg -= s.payload_kg  # collected: on board to the depot
                self.journal.event(
                    now, "delivered", request=s.request_id, app=s.app, seq=s.seq, met=met
                )
                self._check_energy(s, vs)
        if landed or time.monotonic() - f.started_mono > 3600:
            self.journal.update_sortie(f.sortie, status="done", finished=now)
            self.journal.event(now, "landed", sortie=f.sortie)
            self.flight = None
            self._changed_mono = time.monotonic()
