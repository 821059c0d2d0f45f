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
import time
from typing import Any

from uavplan.service.clock import iso
from uavplan.service.dispatch import Dispatching
from uavplan.service.in_flight import Flight, Stop, stops_of
from uavplan.service.journal import WAITING
from uavplan.service.replan import Replanning
from uavplan.service.state import DispatchError
from uavplan.service.vehicle import LinkError, Vehicle, VehicleState

__all__ = [
    "DispatchError",
    "Flight",
    "LinkError",
    "Service",
    "Stop",
    "Vehicle",
    "VehicleState",
    "stops_of",
]


class Service(Replanning, Dispatching):
    """The planning service: journal, tokens, clock, vehicle and the loop that joins them.

    The steps live beside it: :mod:`~uavplan.service.dispatch` (plan a batch, take off),
    :mod:`~uavplan.service.tracking` (follow the mission), :mod:`~uavplan.service.replan`
    (plan the remainder in flight), on the state of :mod:`~uavplan.service.state`.
    """

    # -- called by the API (from worker threads) ----------------------------------------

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
