"""Following the mission in the air (step 7 of the loop): ``MISSION_CURRENT`` past a stop's
sequence number marks it delivered (its time and whether its deadline was met), a landing
ends the sortie, and an energy use that drifts from the plan by more than
``energy_margin_wh`` asks for a replan."""

from __future__ import annotations

import time

from uavplan.service.in_flight import Stop
from uavplan.service.state import ServiceState
from uavplan.service.vehicle import VehicleState


class Tracking(ServiceState):
    """The flight's progress, read from the vehicle's telemetry."""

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
        """Mark each stop the mission has passed delivered (with its arrival and whether its
        deadline was met), or failed when the sortie ended before it; end the flight on
        landing, or an hour (wall time) after take-off."""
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
