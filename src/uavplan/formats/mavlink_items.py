"""A plan as MAVLink ``MISSION_ITEM_INT`` mission items: the one list every mission file is
written from, and the items an on-board service uploads.

The mission, item by item:

1. ``NAV_TAKEOFF`` at the depot to the cruise altitude;
2. for each stop, in planned order: ``DO_CHANGE_SPEED`` to that leg's planned ground speed;
   ``NAV_WAYPOINT`` at the stop with a zero hold; at a delivery the release of that parcel's
   payload bay (``DO_SET_SERVO`` for a servo bay, ``DO_GRIPPER`` release for a gripper bay;
   without bays the ``--release`` action: ``DO_GRIPPER``, ``DO_WINCH`` deliver or
   ``DO_SET_SERVO``), at a pickup with a gripper ``DO_GRIPPER`` grab; then
   ``NAV_LOITER_TIME`` at the same place for the stop's hover, ``max(service_s,
   min_hold_s)``, rounded up to whole seconds for ArduPilot (which stores it so). The
   autopilot brakes to a stop at the waypoint because the next navigation item is at the
   same place, runs the release on arrival, then hovers: the parcel leaves in the hover;
3. the return: ``DO_CHANGE_SPEED`` to the return leg's planned speed, ``NAV_WAYPOINT`` at the
   depot (zero hold), ``NAV_LAND`` at the depot. A mission leg keeps the planned speed on
   both firmwares; ``NAV_RETURN_TO_LAUNCH`` would hand over to the firmware's return mode,
   which flies its own speed (PX4: ``MPC_XY_CRUISE``) and altitude (``RTL_RETURN_ALT``).

Positions are integers, degrees x 1e7 (``x`` latitude, ``y`` longitude); ``z`` is metres above
home. Navigation items use ``MAV_FRAME_GLOBAL_RELATIVE_ALT_INT``, commands
``MAV_FRAME_MISSION``. NaN in a param means "unchanged / autopilot default" (yaw).

The list is firmware-specific: ArduPilot's begins with home at seq 0 (:func:`upload_items`),
PX4's with the take-off. Every writer resolves the firmware first
(:meth:`~uavplan.formats.mission.MissionOptions.for_format`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any

from uavplan.bays import PayloadBay
from uavplan.formats import FormatError
from uavplan.formats.mission import FIRMWARES, MissionOptions, Positions, wgs84_positions
from uavplan.schedule import Plan

# MAVLink numbers (common.xml); tests check them against pymavlink's constants.
MAV_FRAME_GLOBAL = 0
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_TIME = 19
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_CMD_DO_SET_SERVO = 183
MAV_CMD_DO_GRIPPER = 211
MAV_CMD_DO_WINCH = 42600
GRIPPER_ACTION_RELEASE = 0
GRIPPER_ACTION_GRAB = 1
WINCH_DELIVER = 4
SPEED_TYPE_GROUND = 1

NAV_COMMANDS = frozenset(
    {
        MAV_CMD_NAV_WAYPOINT,
        MAV_CMD_NAV_LOITER_TIME,
        MAV_CMD_NAV_LAND,
        MAV_CMD_NAV_TAKEOFF,
        MAV_CMD_NAV_RETURN_TO_LAUNCH,
    }
)
"""Commands whose x, y, z are a position (the rest carry plain parameters)."""

COMMAND_NAMES = {
    MAV_CMD_NAV_WAYPOINT: "NAV_WAYPOINT",
    MAV_CMD_NAV_LOITER_TIME: "NAV_LOITER_TIME",
    MAV_CMD_NAV_LAND: "NAV_LAND",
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


def _bay_item(bay: PayloadBay) -> MissionItem:
    if bay.kind == "servo":
        return _do(MAV_CMD_DO_SET_SERVO, bay.channel, bay.pwm)
    return _do(MAV_CMD_DO_GRIPPER, bay.gripper, GRIPPER_ACTION_RELEASE)


def release_item(
    options: MissionOptions, payload_kg: float, bay: PayloadBay | None = None
) -> MissionItem | None:
    """The payload action at a stop that drops (``payload_kg`` > 0) or picks up a parcel:
    the release of its bay if it has one, else the ``--release`` action."""
    if payload_kg > 0:
        if bay is not None:
            return _bay_item(bay)
        if options.release == "gripper":
            return _do(MAV_CMD_DO_GRIPPER, options.gripper_id, GRIPPER_ACTION_RELEASE)
        if options.release == "winch":
            return _do(MAV_CMD_DO_WINCH, options.winch_id, WINCH_DELIVER)
        if options.release == "servo":
            return _do(MAV_CMD_DO_SET_SERVO, options.servo_channel, options.servo_pwm)
        return None
    if payload_kg < 0:
        if bay is not None and bay.kind == "gripper":
            return _do(MAV_CMD_DO_GRIPPER, bay.gripper, GRIPPER_ACTION_GRAB)
        if bay is None and options.release == "gripper":
            return _do(MAV_CMD_DO_GRIPPER, options.gripper_id, GRIPPER_ACTION_GRAB)
    return None


def stop_bays(plan: Plan, options: MissionOptions) -> dict[str, PayloadBay]:
    """The bay each visited delivery releases, checked: with bays, every delivery has its
    own; without, one gripper, one servo or one winch hook cannot release several parcels
    (each holds one parcel; DO_WINCH deliver lowers and releases the one on the hook). Raises
    :class:`~uavplan.formats.FormatError` with one line otherwise."""
    problem = plan.problem
    bays = {b.id: b for b in problem.payload_bays}
    by_id = {w.id: w for w in problem.waypoints}
    deliveries = [s.id for s in plan.stops if s.payload_kg > 0]
    if not bays:
        if options.release in ("gripper", "servo", "winch") and len(deliveries) > 1:
            what = {"gripper": "gripper", "servo": "servo", "winch": "winch hook"}
            raise FormatError(
                f"--release {options.release}: {len(deliveries)} deliveries but one"
                f" {what[options.release]}, which holds one parcel and releases only once; give"
                " each delivery a payload bay (problem payload_bays, waypoint bay) or use"
                " --release none"
            )
        return {}
    if len(deliveries) > len(bays):
        raise FormatError(
            f"payload_bays: {len(deliveries)} deliveries in the plan but {len(bays)} bays"
        )
    out: dict[str, PayloadBay] = {}
    used: dict[str, str] = {}
    for sid in deliveries:
        bay_id = by_id[sid].bay
        if bay_id is None:
            raise FormatError(f"waypoints: delivery {sid!r} has no bay (the problem lists bays)")
        if bay_id in used:
            raise FormatError(
                f"payload_bays: bay {bay_id!r} holds one parcel, but deliveries"
                f" {used[bay_id]!r} and {sid!r} both use it"
            )
        used[bay_id] = sid
        out[sid] = bays[bay_id]
    for s in plan.stops:
        bay_id = by_id[s.id].bay
        if s.payload_kg < 0 and bay_id is not None:
            out[s.id] = bays[bay_id]
    return out


def uses_gripper(plan: Plan, options: MissionOptions, fmt: str) -> bool:
    """Whether the ``fmt`` mission of ``plan`` is for PX4 and operates a gripper
    (``DO_GRIPPER``, which PX4 runs only with its payload deliverer enabled, PD_GRIPPER_EN)."""
    if options.for_plan(plan, fmt).firmware != "px4":
        return False
    bays = {b.id: b for b in plan.problem.payload_bays}
    by_id = {w.id: w for w in plan.problem.waypoints}
    for stop in plan.stops:
        if stop.payload_kg == 0:
            continue
        bay = bays.get(by_id[stop.id].bay or "")
        if (bay.kind == "gripper") if bay is not None else options.release == "gripper":
            return True
    return False


def hover_s(options: MissionOptions, service_s: float) -> float:
    """The hover (s) a stop's ``NAV_LOITER_TIME`` holds: ``max(service_s, min_hold_s)``,
    rounded up to whole seconds for ArduPilot."""
    h = max(service_s, options.min_hold_s)
    if options.firmware == "ardupilot":
        return float(math.ceil(h - 1e-9))
    return h


def mission_items(
    plan: Plan, options: MissionOptions, positions: Positions | None = None
) -> list[MissionItem]:
    """The mission of ``plan`` (see the module docstring), sequence numbers from 0, the first
    item current. Home is not an item (``home_item`` gives ArduPilot's seq-0 home).

    Reads only ``plan.legs`` and ``plan.stops`` (the evaluator's output) and the problem's
    positions and bays. Raises :class:`~uavplan.formats.FormatError` for an infeasible plan,
    a local-frame problem without ``options.origin``, unresolved firmware, and releases that
    cannot drop each parcel at its own stop (:func:`stop_bays`).
    """
    if not plan.feasible:
        raise FormatError(
            f"plan: infeasible ({plan.violations[0]}); no mission is written for a plan that"
            " breaks the drone's limits"
        )
    options = options.for_plan(plan, "mavlink")
    bays = stop_bays(plan, options)
    pos = positions if positions is not None else wgs84_positions(plan, options.origin)
    alt = options.altitude_m
    items = [_nav(MAV_CMD_NAV_TAKEOFF, pos.depot, alt)]
    stops = {s.id: s for s in plan.stops}
    for leg in plan.legs:
        items.append(_do(MAV_CMD_DO_CHANGE_SPEED, SPEED_TYPE_GROUND, leg.speed_ms, -1.0))
        if leg.to_id == "depot":
            items.append(
                _nav(MAV_CMD_NAV_WAYPOINT, pos.depot, alt, p1=0.0, p2=options.acceptance_m)
            )
            items.append(_nav(MAV_CMD_NAV_LAND, pos.depot, 0.0))
            continue
        stop = stops[leg.to_id]
        here = pos.waypoints[stop.id]
        items.append(_nav(MAV_CMD_NAV_WAYPOINT, here, alt, p1=0.0, p2=options.acceptance_m))
        action = release_item(options, stop.payload_kg, bays.get(stop.id))
        if action is not None:
            items.append(action)
        items.append(_nav(MAV_CMD_NAV_LOITER_TIME, here, alt, p1=hover_s(options, stop.service_s)))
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


def to_json(plan: Plan, options: MissionOptions) -> dict[str, Any]:
    """``uavplan export --format mavlink``: the firmware the list is for, whether it starts
    with a home item, and the upload items as JSON objects."""
    items = upload_items(plan, options)
    return {
        "firmware": options.firmware,
        "autopilot": FIRMWARES[str(options.firmware)],
        "home_item": options.firmware == "ardupilot",
        "items": [it.to_dict() for it in items],
    }
