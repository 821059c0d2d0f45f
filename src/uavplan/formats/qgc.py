"""QGroundControl ``.plan`` files (JSON, ``fileType: "Plan"``): export a plan, import a problem.

Export writes the items of :func:`uavplan.formats.mavlink_items.mission_items` as QGC
``SimpleItem`` objects, with home (``plannedHomePosition``) at the depot. The version numbers
are the ones QGroundControl writes and MAVSDK's importer requires: file ``version`` 1,
``mission.version`` 2, ``geoFence.version`` 2, ``rallyPoints.version`` 2.

Import reads the planned home position as the depot and each ``NAV_WAYPOINT`` as a waypoint
(except one followed by a ``NAV_LAND`` at the same place: the return);
a sidecar table (CSV or JSON), keyed by the item's sequence number as QGroundControl shows it
(``seq``, from 1; home is 0) or by waypoint ``id`` (default ``wp<seq>``), gives payload,
deadline and application. Other items (take-off, camera commands, return to launch, ...) are
not places to deliver: they are ignored and listed.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uavplan.formats import FormatError
from uavplan.formats.mavlink_items import (
    COMMAND_NAMES,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    MissionItem,
    mission_items,
)
from uavplan.formats.mission import FIRMWARES, VEHICLES, MissionOptions, wgs84_positions
from uavplan.jsonio import as_finite, dumps_json, parse_json
from uavplan.numbers_in import number
from uavplan.schedule import Plan

PLAN_VERSION = 1
MISSION_VERSION = 2
GEOFENCE_VERSION = 2
RALLY_VERSION = 2
ALTITUDE_MODE_RELATIVE = 1
"""QGroundControl's AltitudeMode for altitudes relative to home."""

_INT_TO_FLOAT_FRAME = {
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: MAV_FRAME_GLOBAL_RELATIVE_ALT,
    5: 0,
    11: 10,
}
"""MISSION_ITEM_INT frames -> the float-form frame numbers a .plan file uses."""
OTHER_COMMANDS = {
    17: "NAV_LOITER_UNLIM",
    19: "NAV_LOITER_TIME",
    21: "NAV_LAND",
    177: "DO_JUMP",
    195: "DO_SET_ROI_LOCATION",
    201: "DO_SET_ROI",
    203: "DO_DIGICAM_CONTROL",
    206: "DO_SET_CAM_TRIGG_DIST",
    2000: "IMAGE_START_CAPTURE",
    2001: "IMAGE_STOP_CAPTURE",
    2500: "VIDEO_START_CAPTURE",
    2501: "VIDEO_STOP_CAPTURE",
}
"""Names of other commands a plan may hold, for the list of what an import ignored."""
GLOBAL_FRAMES = {
    0: "GLOBAL",
    3: "GLOBAL_RELATIVE_ALT",
    5: "GLOBAL_INT",
    6: "GLOBAL_RELATIVE_ALT_INT",
    10: "GLOBAL_TERRAIN_ALT",
    11: "GLOBAL_TERRAIN_ALT_INT",
}
"""Frames whose x, y are latitude and longitude: the ones a waypoint can be placed in."""


def _json_param(x: float) -> float | None:
    return None if math.isnan(x) else x


def plan_item(item: MissionItem) -> dict[str, Any]:
    """One mission item as a QGroundControl ``SimpleItem`` (float-form frame, degrees)."""
    frame = _INT_TO_FLOAT_FRAME.get(item.frame, item.frame)
    params: list[float | None] = [
        _json_param(p) for p in (item.param1, item.param2, item.param3, item.param4)
    ]
    out: dict[str, Any] = {}
    if item.is_position:
        params += [item.x / 1e7, item.y / 1e7, item.z]
        out = {
            "AMSLAltAboveTerrain": None,
            "Altitude": item.z,
            "AltitudeMode": ALTITUDE_MODE_RELATIVE,
        }
    else:
        params += [float(item.x), float(item.y), item.z]
    out.update(
        {
            "autoContinue": bool(item.autocontinue),
            "command": item.command,
            "doJumpId": item.seq + 1,
            "frame": frame,
            "params": params,
            "type": "SimpleItem",
        }
    )
    return out


def mean_speed_ms(plan: Plan) -> float:
    """Distance-weighted mean planned speed (m/s): flown distance / flight time."""
    dist = sum(leg.distance_m for leg in plan.legs)
    time = sum(leg.arrive_s - leg.depart_s for leg in plan.legs)
    if time <= 0 or dist <= 0:
        return float(plan.legs[0].speed_ms) if plan.legs else 5.0
    return dist / time


def to_plan_dict(plan: Plan, options: MissionOptions) -> dict[str, Any]:
    """The QGroundControl plan document of ``plan``.

    ``cruiseSpeed`` and ``hoverSpeed`` (m/s) are the distance-weighted mean planned speed
    (QGroundControl uses them only for time estimates; each leg's own speed is set by its
    DO_CHANGE_SPEED item).
    """
    options = options.for_plan(plan, "qgc")
    pos = wgs84_positions(plan, options.origin, "a QGroundControl plan")
    items = mission_items(plan, options, pos)
    speed = round(mean_speed_ms(plan), 3)
    return {
        "fileType": "Plan",
        "geoFence": {"circles": [], "polygons": [], "version": GEOFENCE_VERSION},
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": speed,
            "firmwareType": FIRMWARES[str(options.firmware)],
            "globalPlanAltitudeMode": ALTITUDE_MODE_RELATIVE,
            "hoverSpeed": speed,
            "items": [plan_item(it) for it in items],
            "plannedHomePosition": [
                round(pos.depot[0], 7),
                round(pos.depot[1], 7),
                options.home_alt_m,
            ],
            "vehicleType": VEHICLES[options.vehicle],
            "version": MISSION_VERSION,
        },
        "rallyPoints": {"points": [], "version": RALLY_VERSION},
        "version": PLAN_VERSION,
    }


def to_plan_text(plan: Plan, options: MissionOptions) -> str:
    """The ``.plan`` file text (JSON, 4-space indent as QGroundControl writes)."""
    return dumps_json(to_plan_dict(plan, options), indent=4) + "\n"


# ---------------------------------------------------------------------------------------
# Import.


@dataclass(frozen=True)
class PlacedWaypoint:
    """A NAV_WAYPOINT of a .plan: QGroundControl sequence number (from 1) and position."""

    seq: int
    lat: float
    lon: float
    alt_m: float


@dataclass(frozen=True)
class PlanContents:
    """What a .plan holds for planning: home (lat, lon, alt AMSL), waypoints, and one line per
    ignored item saying what it was."""

    home: tuple[float, float, float]
    waypoints: tuple[PlacedWaypoint, ...]
    ignored: tuple[str, ...]


def read_plan(data: Any, where: str = "plan") -> PlanContents:
    """Read the depot and waypoints of a parsed QGroundControl plan document.

    Raises :class:`FormatError` for a document that is not a QGC plan, a NAV_WAYPOINT in a
    frame without a latitude and longitude, or a malformed item.
    """
    if not isinstance(data, Mapping) or data.get("fileType") != "Plan":
        raise FormatError(f'{where}: not a QGroundControl plan (no "fileType": "Plan")')
    mission = data.get("mission")
    if not isinstance(mission, Mapping):
        raise FormatError(f"{where}.mission: missing or not an object")
    home = mission.get("plannedHomePosition")
    if not isinstance(home, list) or len(home) < 2 or None in (hl := [as_finite(h) for h in home]):
        raise FormatError(
            f"{where}.mission.plannedHomePosition: missing or not [lat, lon, alt] (finite numbers)"
        )
    home_lat, home_lon = float(hl[0] or 0.0), float(hl[1] or 0.0)
    alt = float(hl[2] or 0.0) if len(hl) > 2 else 0.0
    _check_latlon(home_lat, home_lon, f"{where}.mission.plannedHomePosition")
    items = mission.get("items")
    if not isinstance(items, list):
        raise FormatError(f"{where}.mission.items: missing or not a list")
    wps: list[PlacedWaypoint] = []
    ignored: list[str] = []
    for i, item in enumerate(items):
        at = f"{where}.mission.items[{i}]"
        if not isinstance(item, Mapping):
            raise FormatError(f"{at}: not an object")
        kind = item.get("type")
        seq = item.get("doJumpId", i + 1)
        if kind != "SimpleItem":
            name = item.get("complexItemType", kind)
            ignored.append(f"item {i + 1}: {name} (complex item, not a place to deliver)")
            continue
        command = item.get("command")
        if not isinstance(command, int) or isinstance(command, bool):
            raise FormatError(f"{at}.command: missing or not an integer")
        if not isinstance(seq, int) or isinstance(seq, bool):
            raise FormatError(f"{at}.doJumpId: not an integer")
        if command != MAV_CMD_NAV_WAYPOINT:
            name = COMMAND_NAMES.get(command) or OTHER_COMMANDS.get(command, "command")
            ignored.append(f"item {seq}: {name} ({command}), not a place to deliver")
            continue
        frame = item.get("frame")
        if not isinstance(frame, int) or isinstance(frame, bool) or frame not in GLOBAL_FRAMES:
            raise FormatError(
                f"{at}.frame: NAV_WAYPOINT in frame {frame!r:.40}, which has no latitude and"
                f" longitude (placeable frames: {', '.join(map(str, GLOBAL_FRAMES))})"
            )
        params = item.get("params")
        if not isinstance(params, list) or len(params) != 7:
            raise FormatError(f"{at}.params: must be a list of 7 numbers")
        lat, lon, z = (as_finite(v) for v in params[4:7])
        for name, v, raw in (("latitude", lat, params[4]), ("longitude", lon, params[5])):
            if v is None:
                raise FormatError(f"{at}.params: {name} is {raw!r:.40}, not a finite number")
        assert lat is not None and lon is not None
        _check_latlon(lat, lon, f"{at}.params")
        if _lands_here(items, i, lat, lon):
            ignored.append(f"item {seq}: NAV_WAYPOINT before a NAV_LAND there (the return)")
            continue
        wps.append(PlacedWaypoint(seq, lat, lon, z if z is not None else 0.0))
    if not wps:
        raise FormatError(f"{where}: no NAV_WAYPOINT items, so no places to deliver")
    return PlanContents((home_lat, home_lon, alt), tuple(wps), tuple(ignored))


_NAV_NUMBERS = frozenset({16, 17, 18, 19, 20, 21, 22})


def _lands_here(items: Sequence[Any], i: int, lat: float, lon: float) -> bool:
    """Whether the next navigation item after ``items[i]`` is a NAV_LAND at (lat, lon): the
    return leg of a mission (``uavplan export`` ends with one), not a place to deliver."""
    for item in items[i + 1 :]:
        if not isinstance(item, Mapping) or item.get("command") not in _NAV_NUMBERS:
            continue
        params = item.get("params")
        if item.get("command") != 21 or not isinstance(params, list) or len(params) != 7:
            return False
        return bool(params[4] == lat and params[5] == lon)
    return False


def _check_latlon(lat: float, lon: float, at: str) -> None:
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise FormatError(f"{at}: ({lat}, {lon}) is not a latitude, longitude in degrees")


_SIDE = {"seq", "id", "payload_kg", "deadline_s", "app", "service_s", "bay"}


def read_sidecar(path: Path) -> list[dict[str, Any]]:
    """Rows of a requests sidecar: CSV with a header, or JSON (a list of objects, or an
    object keyed by seq or id). Columns: ``seq`` and/or ``id``, ``payload_kg``,
    ``deadline_s``, ``app``, optional ``service_s`` and ``bay`` (the id of the payload bay
    the parcel sits in, one of the problem's ``payload_bays``)."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(f"{path}: cannot be read ({exc})") from None
    rows: list[dict[str, Any]]
    if path.suffix.lower() == ".json":
        data = parse_json(text, str(path), FormatError)
        if isinstance(data, Mapping):
            rows = []
            for key, val in data.items():
                if not isinstance(val, Mapping):
                    raise FormatError(f"{path}: entry {key!r} is not an object")
                row = dict(val)
                row.setdefault("seq" if key.isdigit() else "id", key)
                rows.append(row)
        elif isinstance(data, list) and all(isinstance(r, Mapping) for r in data):
            rows = [dict(r) for r in data]
        else:
            raise FormatError(f"{path}: must be a list of objects or an object of objects")
    else:
        reader = csv.DictReader(io.StringIO(text))
        if reader.fieldnames is None:
            raise FormatError(f"{path}: empty CSV (need a header row)")
        rows = [
            {
                k.strip(): (v.strip() if isinstance(v, str) else v)
                for k, v in r.items()
                if k is not None
            }
            for r in reader
        ]
    for i, r in enumerate(rows):
        unknown = sorted(set(r) - _SIDE)
        if unknown:
            raise FormatError(f"{path}: row {i + 1}: unknown column {unknown[0]!r}")
        if not r.get("seq") and not r.get("id"):
            raise FormatError(f"{path}: row {i + 1}: needs a seq or an id")
    return rows


def _num(row: Mapping[str, Any], key: str, where: str, default: float | None = None) -> float:
    v = row.get(key)
    if v is None or v == "":
        if default is None:
            raise FormatError(f"{where}.{key}: missing")
        return default
    return number(v, f"{where}.{key}", FormatError, not_finite="must be finite", text=True)


def to_problem_dict(
    contents: PlanContents,
    rows: Sequence[Mapping[str, Any]],
    *,
    name: str,
    drone: Any = "quad-1kg",
    sidecar: str = "requests",
    payload_bays: Sequence[Any] | None = None,
) -> dict[str, Any]:
    """A problem JSON document: depot at home, one waypoint per NAV_WAYPOINT with its row,
    and ``payload_bays`` (the problem file's list, :mod:`uavplan.bays`) when given.

    Raises :class:`FormatError` for a waypoint without a row, a row naming no waypoint, two
    rows for one waypoint, or rows that name bays when no bays are given.
    """
    by_seq = {w.seq: w for w in contents.waypoints}
    default_ids = {f"wp{w.seq}": w.seq for w in contents.waypoints}
    matched: dict[int, Mapping[str, Any]] = {}
    for i, r in enumerate(rows):
        where = f"{sidecar} row {i + 1}"
        seq_v = r.get("seq")
        if seq_v not in (None, ""):
            try:
                seq = int(str(seq_v))
            except ValueError:
                raise FormatError(f"{where}.seq: not an integer: {seq_v!r}") from None
            if seq not in by_seq:
                raise FormatError(
                    f"{where}.seq: {seq} is not a NAV_WAYPOINT of the plan"
                    f" (waypoints: {', '.join(map(str, by_seq))})"
                )
        else:
            rid = str(r.get("id"))
            if rid not in default_ids:
                raise FormatError(
                    f"{where}.id: {rid!r} names no waypoint (give seq, or an id among"
                    f" {', '.join(default_ids)})"
                )
            seq = default_ids[rid]
        if seq in matched:
            raise FormatError(f"{where}: a second row for waypoint seq {seq}")
        matched[seq] = r
    missing = [w.seq for w in contents.waypoints if w.seq not in matched]
    if missing:
        raise FormatError(
            f"{sidecar}: no row for NAV_WAYPOINT seq {', '.join(map(str, missing))}"
            " (every waypoint needs payload_kg, deadline_s and app)"
        )
    waypoints: list[dict[str, Any]] = []
    for w in contents.waypoints:
        r = matched[w.seq]
        where = f"{sidecar} seq {w.seq}"
        app = r.get("app")
        if not isinstance(app, str) or not app:
            raise FormatError(f"{where}.app: missing")
        wp: dict[str, Any] = {
            "id": str(r.get("id") or f"wp{w.seq}"),
            "lat": w.lat,
            "lon": w.lon,
            "payload_kg": _num(r, "payload_kg", where),
            "deadline_s": _num(r, "deadline_s", where),
            "app": app,
        }
        service = _num(r, "service_s", where, 0.0)
        if service:
            wp["service_s"] = service
        bay = r.get("bay")
        if bay not in (None, ""):
            if payload_bays is None:
                raise FormatError(
                    f"{where}.bay: {bay!r}, but no payload bays are given (--bays: a JSON list"
                    ' such as [{"id": "front", "servo": 9, "pwm": 1900}])'
                )
            wp["bay"] = str(bay)
        waypoints.append(wp)
    doc: dict[str, Any] = {
        "name": name,
        "depot": {"lat": contents.home[0], "lon": contents.home[1]},
        "waypoints": waypoints,
        "drone": drone,
    }
    if payload_bays is not None:
        doc["payload_bays"] = list(payload_bays)
    return doc


def load_plan_file(path: Path) -> PlanContents:
    """Read a QGroundControl ``.plan`` file (see :func:`read_plan`)."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(f"{path}: cannot be read ({exc})") from None
    data = parse_json(text, f"{path}: not a QGroundControl plan", FormatError)
    return read_plan(data, str(path))
