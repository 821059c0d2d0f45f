"""Planning the remainder in flight (step 8 of the loop): from where the drone is (position,
clock, parcels on board, energy left), keeping what was delivered, and replacing the mission
with the safe sequence (pause -> upload -> set the current item -> resume); a remainder that
cannot keep the reserve sends the drone straight home."""

from __future__ import annotations

import asyncio
import math
import time
from typing import Any

from uavplan.service.in_flight import stops_of
from uavplan.service.journal import WAITING
from uavplan.service.remainder import first_resume_seq, home_items, remainder_items
from uavplan.service.sortie import CannotKeepReserve, StartState, plan_sortie
from uavplan.service.tracking import Tracking
from uavplan.service.vehicle import LinkError, VehicleState


class Replanning(Tracking):
    """The replan of a flying sortie and the return home."""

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
