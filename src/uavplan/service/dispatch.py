"""Planning a batch and flying it (steps 3-6 of the loop): the start state read from the
vehicle, the sortie planned from the waiting requests (each told ``planned`` with its
predicted arrival, or ``deferred`` with the reason), and on dispatch the plan made again from
take-off, uploaded whole and started."""

from __future__ import annotations

import asyncio
import contextlib
import math
from typing import Any

from uavplan.formats.mavlink_items import upload_items
from uavplan.service.in_flight import Flight, stops_of
from uavplan.service.journal import WAITING
from uavplan.service.sortie import SortiePlan, StartState, plan_sortie
from uavplan.service.state import DispatchError, ServiceState
from uavplan.service.vehicle import LinkError, VehicleState


class Dispatching(ServiceState):
    """The batch's plan and the take-off."""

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
