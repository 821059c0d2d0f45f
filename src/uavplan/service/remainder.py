"""The mission items of an in-flight remainder: the plan from where the drone is, as the
``MISSION_ITEM_INT`` list an autopilot takes in flight.

It is the list :func:`uavplan.formats.mavlink_items.mission_items` writes for the plan,
without the take-off (the drone is in the air): a speed change and a ``NAV_WAYPOINT`` per
stop with its release and hover, the return to a ``NAV_WAYPOINT`` at the depot and
``NAV_LAND``. ArduPilot's list keeps home as item 0; sequence numbers run 0..n-1 and exactly
one item is current: the first after home, where the vehicle resumes.
"""

from __future__ import annotations

from dataclasses import replace

from uavplan.formats.mavlink_items import (
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    SPEED_TYPE_GROUND,
    MissionItem,
    degrees_e7,
    home_item,
    mission_items,
)
from uavplan.formats.mission import MissionOptions, Positions
from uavplan.schedule import Plan
from uavplan.service.config import Config


def positions_of(plan: Plan) -> Positions:
    """WGS84 positions (degrees) of the depot and the waypoints of a service plan (the
    service's problems are always in WGS84)."""
    p = plan.problem
    assert p.depot.lat is not None and p.depot.lon is not None
    wps = {w.id: (float(w.lat or 0.0), float(w.lon or 0.0)) for w in p.waypoints}
    return Positions((p.depot.lat, p.depot.lon), wps)


def _numbered(
    items: list[MissionItem], options: MissionOptions, pos: Positions
) -> list[MissionItem]:
    if options.firmware == "ardupilot":
        items = [home_item(pos, options), *items]
    first = 1 if options.firmware == "ardupilot" else 0
    return [replace(it, seq=i, current=int(i == first)) for i, it in enumerate(items)]


def remainder_items(plan: Plan, options: MissionOptions) -> list[MissionItem]:
    """The remainder of ``plan`` (a plan with the core's start state) without take-off,
    numbered for ``options.firmware`` (module docstring)."""
    pos = positions_of(plan)
    items = [it for it in mission_items(plan, options, pos) if it.command != MAV_CMD_NAV_TAKEOFF]
    return _numbered(items, options, pos)


def home_items(config: Config, options: MissionOptions, speed_ms: float) -> list[MissionItem]:
    """Straight home: a speed change, a ``NAV_WAYPOINT`` at the depot, ``NAV_LAND``."""
    lat, lon = config.depot
    pos = Positions((lat, lon), {})
    alt = options.altitude_m
    x, y = degrees_e7(lat), degrees_e7(lon)
    items = [
        MissionItem(
            0, 2, MAV_CMD_DO_CHANGE_SPEED, 0, 1, SPEED_TYPE_GROUND, speed_ms, -1.0, 0.0, 0, 0, 0.0
        ),
        MissionItem(
            0,
            6,
            MAV_CMD_NAV_WAYPOINT,
            0,
            1,
            0.0,
            options.acceptance_m,
            0.0,
            float("nan"),
            x,
            y,
            alt,
        ),
        MissionItem(0, 6, MAV_CMD_NAV_LAND, 0, 1, 0.0, 0.0, 0.0, float("nan"), x, y, 0.0),
    ]
    return _numbered(items, options, pos)


def first_resume_seq(options: MissionOptions) -> int:
    """The item the vehicle resumes at after an in-flight upload."""
    return 1 if options.firmware == "ardupilot" else 0
