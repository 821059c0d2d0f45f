"""A plan as a GeoJSON FeatureCollection (RFC 7946, WGS84 [lon, lat]).

Features, each with a ``kind`` property:

- ``depot``: Point.
- ``stop``: Point per visited waypoint in flight order, properties ``id``, ``app``,
  ``deadline`` (s after departure), ``arrival`` (s), ``met`` (bool), ``payload`` (kg dropped;
  negative: picked up), ``service`` (s) and ``order`` (1-based).
- ``skipped``: Point per waypoint the plan does not visit (``id``, ``app``, ``deadline``,
  ``payload``; ``met`` false).
- ``leg``: LineString per flight, properties ``from``, ``to``, ``speed`` (m/s), ``mass``
  (kg carried), ``energy`` (Wh of flight), ``hover_energy`` (Wh at ``to``), ``distance``
  (m), ``depart`` and ``arrival`` (s).

Coordinates are rounded to 7 decimals (about 1 cm). Local-frame problems need an origin.
"""

from __future__ import annotations

from typing import Any

from uavplan.formats.mission import wgs84_positions
from uavplan.schedule import Plan


def _pt(lat_lon: tuple[float, float]) -> list[float]:
    return [round(lat_lon[1], 7), round(lat_lon[0], 7)]


def _feature(geometry: dict[str, Any], props: dict[str, Any]) -> dict[str, Any]:
    return {"type": "Feature", "geometry": geometry, "properties": props}


def to_geojson(plan: Plan, origin: tuple[float, float] | None = None) -> dict[str, Any]:
    """The FeatureCollection of ``plan`` (see the module docstring)."""
    pos = wgs84_positions(plan, origin, "a GeoJSON export")
    wps = {w.id: w for w in plan.problem.waypoints}
    feats: list[dict[str, Any]] = [
        _feature({"type": "Point", "coordinates": _pt(pos.depot)}, {"kind": "depot", "id": "depot"})
    ]
    for k, s in enumerate(plan.stops, start=1):
        feats.append(
            _feature(
                {"type": "Point", "coordinates": _pt(pos.waypoints[s.id])},
                {
                    "kind": "stop",
                    "id": s.id,
                    "app": s.app,
                    "deadline": s.deadline_s,
                    "arrival": s.arrive_s,
                    "met": s.met,
                    "payload": s.payload_kg,
                    "service": s.service_s,
                    "order": k,
                },
            )
        )
    for sid in plan.skipped:
        w = wps[sid]
        feats.append(
            _feature(
                {"type": "Point", "coordinates": _pt(pos.waypoints[sid])},
                {
                    "kind": "skipped",
                    "id": sid,
                    "app": w.app,
                    "deadline": w.deadline_s,
                    "arrival": None,
                    "met": False,
                    "payload": w.payload_kg,
                },
            )
        )
    for leg in plan.legs:
        a = pos.depot if leg.from_id == "depot" else pos.waypoints[leg.from_id]
        b = pos.depot if leg.to_id == "depot" else pos.waypoints[leg.to_id]
        feats.append(
            _feature(
                {"type": "LineString", "coordinates": [_pt(a), _pt(b)]},
                {
                    "kind": "leg",
                    "from": leg.from_id,
                    "to": leg.to_id,
                    "speed": leg.speed_ms,
                    "mass": leg.mass_kg,
                    "energy": leg.energy_wh,
                    "hover_energy": leg.hover_energy_wh,
                    "distance": leg.distance_m,
                    "depart": leg.depart_s,
                    "arrival": leg.arrive_s,
                },
            )
        )
    return {
        "type": "FeatureCollection",
        "properties": {
            "problem": plan.problem.name,
            "method": plan.method,
            "met": plan.met,
            "missed": plan.missed,
            "energy_wh": plan.energy_wh,
            "duration_s": plan.duration_s,
        },
        "features": feats,
    }
