"""The sortie in the air: its stops (:class:`Stop`, each with its waypoint's mission sequence
number and the energy planned up to it), what is on board (:class:`Flight`), and the mapping
of a planned sortie onto its uploaded mission items (:func:`stops_of`)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from uavplan.formats.mavlink_items import MAV_CMD_NAV_WAYPOINT, MissionItem
from uavplan.service.sortie import SortiePlan
from uavplan.service.vehicle import VehicleState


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
