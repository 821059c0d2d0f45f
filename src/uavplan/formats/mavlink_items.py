"""A plan as MAVLink ``MISSION_ITEM_INT`` mission items: the one list every mission file is
written from, and the items an on-board service uploads.

The mission, item by item:

1. ``NAV_TAKEOFF`` at the depot to the cruise altitude;
2. for each stop, in planned order: ``DO_CHANGE_SPEED`` to that leg's planned ground speed,
   ``NAV_WAYPOINT`` at the stop holding (param1) ``max(service_s, min_hold_s)`` seconds, and
   at a delivery the payload-release action (``DO_GRIPPER`` release, ``DO_WINCH`` deliver or
   ``DO_SET_SERVO``; at a pickup with a gripper, ``DO_GRIPPER`` grab);
3. ``DO_CHANGE_SPEED`` to the return leg's speed, then ``NAV_RETURN_TO_LAUNCH``.

Positions are integers, degrees x 1e7 (``x`` latitude, ``y`` longitude); ``z`` is metres above
home. Navigation items use ``MAV_FRAME_GLOBAL_RELATIVE_ALT_INT``, commands
``MAV_FRAME_MISSION``. NaN in a param means "unchanged / autopilot default" (yaw).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any

from uavplan.formats import FormatError
from uavplan.formats.mission import MissionOptions, Positions, wgs84_positions
from uavplan.schedule import Plan

# MAVLink numbers (common.xml); tests check them against pymavlink's constants.
MAV_FRAME_GLOBAL = 0
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_CMD_DO_SET_SERVO = 183
MAV_CMD_DO_GRIPPER = 211
MAV_CMD_DO_WINCH = 42600
GRIPPER_ACTION_RELEASE = 0
GRIPPER_ACTION_GRAB = 1
WINCH_DELIVER = 4
SPEED_TYPE_GROUND = 1

NAV_COMMANDS = frozenset({MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_RETURN_TO_LAUNCH})
"""Commands whose x, y, z are a position (the rest carry plain parameters)."""

COMMAND_NAMES = {
    MAV_CMD_NAV_WAYPOINT: "NAV_WAYPOINT",
    MAV_CMD_NAV_RETURN_TO_LAUNCH: "NAV_RETURN_TO_LAUNCH",
    MAV_CMD_NAV_TAKEOFF: "NAV_TAKEOFF",
    MAV_CMD_DO_CHANGE_SPEED: "DO_CHANGE_SPEED",
    MAV_CMD_DO_SET_SERVO: "DO_SET_SERVO",
    MAV_CMD_DO_GRIPPER: "DO_GRIPPER",
    MAV_CMD_DO_WINCH: "DO_WINCH",
}


def degrees_e7(deg: float) -> int:
    """Degrees -> the int32 MAVLink carries (degrees x 1e7, rounded to nearest)."""
    return round(deg * 1e7)


@dataclass(frozen=True)
class MissionItem:
    """The fields of one MAVLink ``MISSION_ITEM_INT`` (target ids left to the uploader).

    ``x``/``y`` are latitude/longitude in degrees x 1e7 for positions (0 otherwise), ``z``
    metres above home; params as MAVLink defines them for ``command``.
    """

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int = 0

    @property
    def is_position(self) -> bool:
        """True when x, y, z carry a position."""
        return self.command in NAV_COMMANDS and self.command != MAV_CMD_NAV_RETURN_TO_LAUNCH

    def to_dict(self) -> dict[str, Any]:
        """JSON form: the field names of MISSION_ITEM_INT; a NaN param becomes null."""
        d = asdict(self)
        for k in ("param1", "param2", "param3", "param4"):
            if math.isnan(d[k]):
                d[k] = None
        return d


def _nav(
    command: int,
    lat_lon: tuple[float, float],
    alt_m: float,
    p1: float = 0.0,
    p2: float = 0.0,
    p4: float = math.nan,
) -> MissionItem:
    return MissionItem(
        0,
        MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        command,
        0,
        1,
        p1,
        p2,
        0.0,
        p4,
        degrees_e7(lat_lon[0]),
        degrees_e7(lat_lon[1]),
        float(alt_m),
    )


def _do(
    command: int, p1: float = 0.0, p2: float = 0.0, p3: float = 0.0, p4: float = 0.0
) -> MissionItem:
    return MissionItem(0, MAV_FRAME_MISSION, command, 0, 1, p1, p2, p3, p4, 0, 0, 0.0)


def release_item(options: MissionOptions, payload_kg: float) -> MissionItem | None:
    """The payload action at a stop that drops (``payload_kg`` > 0) or picks up a parcel."""
    if payload_kg > 0:
        if options.release == "gripper":
            return _do(MAV_CMD_DO_GRIPPER, options.gripper_id, GRIPPER_ACTION_RELEASE)
        if options.release == "winch":
            return _do(MAV_CMD_DO_WINCH, options.winch_id, WINCH_DELIVER)
        if options.release == "servo":
            return _do(MAV_CMD_DO_SET_SERVO, options.servo_channel, options.servo_pwm)
        return None
    if payload_kg < 0 and options.release == "gripper":
        return _do(MAV_CMD_DO_GRIPPER, options.gripper_id, GRIPPER_ACTION_GRAB)
    return None


def mission_items(
    plan: Plan, options: MissionOptions, positions: Positions | None = None
) -> list[MissionItem]:
    """The mission of ``plan`` (see the module docstring), sequence numbers from 0, the first
    item current. Home is not an item (``home_item`` gives ArduPilot's seq-0 home).

    Reads only ``plan.legs`` and ``plan.stops`` (the evaluator's output) and the problem's
    positions. Raises :class:`~uavplan.formats.FormatError` for an infeasible plan and for a
    local-frame problem without ``options.origin``.
    """
    if not plan.feasible:
        raise FormatError(
            f"plan: infeasible ({plan.violations[0]}); no mission is written for a plan that"
            " breaks the drone's limits"
        )
    pos = positions if positions is not None else wgs84_positions(plan, options.origin)
    alt = options.altitude_m
    items = [_nav(MAV_CMD_NAV_TAKEOFF, pos.depot, alt)]
    stops = {s.id: s for s in plan.stops}
    for leg in plan.legs:
        items.append(_do(MAV_CMD_DO_CHANGE_SPEED, SPEED_TYPE_GROUND, leg.speed_ms, -1.0))
        if leg.to_id == "depot":
            items.append(_do(MAV_CMD_NAV_RETURN_TO_LAUNCH))
            continue
        stop = stops[leg.to_id]
        hold = max(stop.service_s, options.min_hold_s)
        items.append(
            _nav(
                MAV_CMD_NAV_WAYPOINT, pos.waypoints[stop.id], alt, p1=hold, p2=options.acceptance_m
            )
        )
        action = release_item(options, stop.payload_kg)
        if action is not None:
            items.append(action)
    return [replace(it, seq=i, current=int(i == 0)) for i, it in enumerate(items)]


def home_item(positions: Positions, options: MissionOptions) -> MissionItem:
    """ArduPilot's mission item 0: home, a NAV_WAYPOINT at the depot, altitude above sea."""
    lat, lon = positions.depot
    return MissionItem(
        0,
        MAV_FRAME_GLOBAL,
        MAV_CMD_NAV_WAYPOINT,
        0,
        1,
        0.0,
        0.0,
        0.0,
        0.0,
        degrees_e7(lat),
        degrees_e7(lon),
        float(options.home_alt_m),
    )


def upload_items(plan: Plan, options: MissionOptions) -> list[MissionItem]:
    """The items an on-board service uploads: :func:`mission_items`, and for ArduPilot
    (whose mission item 0 is home) home first, the rest numbered from 1."""
    pos = wgs84_positions(plan, options.origin)
    items = mission_items(plan, options, pos)
    if options.firmware != "ardupilot":
        return items
    home = home_item(pos, options)
    return [home] + [replace(it, seq=it.seq + 1) for it in items]


def to_json(plan: Plan, options: MissionOptions) -> list[dict[str, Any]]:
    """``uavplan export --format mavlink``: the upload items as JSON objects."""
    return [it.to_dict() for it in upload_items(plan, options)]
