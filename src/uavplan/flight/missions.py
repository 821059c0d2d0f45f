"""Missions as flown: the navigation steps of a QGC WPL 110 file or a MAVLink item list.

Reads the two layouts ``uavplan export`` writes and the SITL flights use:

- ``.waypoints`` (QGC WPL 110): ArduPilot numbering, item 0 is home;
- ``.json``: a list of ``MISSION_ITEM_INT`` objects (``seq``, ``frame``, ``command``,
  ``param1..4``, ``x``/``y`` in degrees x 1e7, ``z``), with or without a home item at seq 0,
  or an object ``{"firmware": ..., "items": [...]}``.

:func:`nav_steps` turns the items into what the flight model times: a take-off, legs to
positions with the commanded speed in effect, holds, loiters, and the return (RTL or
LAND). Positions become metres East/North of home (:func:`uavplan.geo.to_local`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uavplan import geo
from uavplan.flight.errors import FlightError

NAV_WAYPOINT = 16
NAV_LOITER_TIME = 19
NAV_RETURN_TO_LAUNCH = 20
NAV_LAND = 21
NAV_TAKEOFF = 22
DO_CHANGE_SPEED = 178
NAV_COMMANDS = frozenset(
    {NAV_WAYPOINT, NAV_LOITER_TIME, NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF}
)


class MissionReadError(FlightError):
    """A mission file that cannot be read; the message names the file and the problem."""


@dataclass(frozen=True)
class Item:
    """One mission item: seq, command, params, latitude/longitude (degrees), altitude (m)."""

    seq: int
    command: int
    params: tuple[float, float, float, float]
    lat: float
    lon: float
    alt_m: float


@dataclass(frozen=True)
class Mission:
    """A mission: its items in order, home (lat, lon degrees), and whether item 0 is home."""

    items: tuple[Item, ...]
    home: tuple[float, float]
    has_home_item: bool
    source: str


@dataclass(frozen=True)
class Step:
    """One navigation step the flight model times.

    kind: ``takeoff``, ``waypoint``, ``loiter``, ``rtl`` or ``land``.
    seq: the item's sequence number in the mission.
    x_m, y_m: position East/North of home (m); home for ``rtl``.
    alt_m: altitude above home (m).
    hold_s: commanded hold (waypoint, s) or loiter time (loiter, s).
    speed_ms: commanded ground speed in effect on the leg to this step (m/s); 0 when none
        was commanded (the firmware's default applies).
    speed_just_before: True when a DO_CHANGE_SPEED is the item directly before this one.
    """

    kind: str
    seq: int
    x_m: float
    y_m: float
    alt_m: float
    hold_s: float
    speed_ms: float
    speed_just_before: bool


def _num(x: Any) -> float:
    if x is None:
        return math.nan
    return float(x)


def read_wpl(path: Path) -> Mission:
    """A QGC WPL 110 mission (item 0 home)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    if not lines or not lines[0].startswith("QGC WPL"):
        raise MissionReadError(f"{path.name}: not a QGC WPL file (first line {lines[:1]!r})")
    items = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        f = line.split("\t")
        if len(f) < 12:
            raise MissionReadError(f"{path.name}: line {n}: expected 12 tab-separated fields")
        try:
            items.append(
                Item(
                    int(f[0]),
                    int(f[3]),
                    (float(f[4]), float(f[5]), float(f[6]), float(f[7])),
                    float(f[8]),
                    float(f[9]),
                    float(f[10]),
                )
            )
        except ValueError:
            raise MissionReadError(f"{path.name}: line {n}: not a number") from None
    if not items:
        raise MissionReadError(f"{path.name}: no mission items")
    home = (items[0].lat, items[0].lon)
    return Mission(tuple(items), home, True, path.name)


def read_item_list(path: Path) -> Mission:
    """A MAVLink ``MISSION_ITEM_INT`` list as JSON (with or without a home item)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise MissionReadError(f"{path.name}: not valid JSON ({exc.msg})") from None
    if isinstance(data, dict):
        data = data.get("items")
    if not isinstance(data, list) or not data:
        raise MissionReadError(f"{path.name}: expected a list of mission items")
    items = []
    for d in data:
        try:
            cmd = int(d["command"])
            x, y = int(d.get("x", 0)), int(d.get("y", 0))
            items.append(
                Item(
                    int(d["seq"]),
                    cmd,
                    (
                        _num(d.get("param1")),
                        _num(d.get("param2")),
                        _num(d.get("param3")),
                        _num(d.get("param4")),
                    ),
                    x / 1e7,
                    y / 1e7,
                    float(d.get("z", 0.0)),
                )
            )
        except (KeyError, TypeError, ValueError):
            raise MissionReadError(f"{path.name}: item {d!r:.60} lacks seq/command/x/y") from None
    first = data[0]
    has_home = (
        int(first["seq"]) == 0
        and int(first["command"]) == NAV_WAYPOINT
        and int(first.get("frame", -1)) == 0
    )
    if has_home:
        home = (items[0].lat, items[0].lon)
    else:
        pos = [it for it in items if it.command == NAV_TAKEOFF and (it.lat or it.lon)]
        if not pos:
            raise MissionReadError(f"{path.name}: no home item and no take-off position")
        home = (pos[0].lat, pos[0].lon)
    return Mission(tuple(items), home, has_home, path.name)


def read_mission(path: str | Path) -> Mission:
    """A mission file (``.waypoints`` / ``.txt`` WPL, or ``.json`` item list)."""
    p = Path(path)
    if not p.is_file():
        raise MissionReadError(f"{p}: no such mission file")
    if p.read_text(encoding="utf-8")[:8].startswith("QGC WPL"):
        return read_wpl(p)
    return read_item_list(p)


def nav_steps(mission: Mission) -> list[Step]:
    """The navigation steps of ``mission`` in flight order (home item skipped)."""
    lat0, lon0 = mission.home
    items = list(mission.items[1:] if mission.has_home_item else mission.items)
    steps: list[Step] = []
    speed = 0.0
    just = False
    last_xy = (0.0, 0.0)
    for it in items:
        if it.command == DO_CHANGE_SPEED:
            if it.params[1] > 0:
                speed = it.params[1]
            just = True
            continue
        if it.command not in NAV_COMMANDS:
            just = False
            continue
        has_pos = it.command != NAV_RETURN_TO_LAUNCH and (it.lat != 0.0 or it.lon != 0.0)
        if it.command == NAV_RETURN_TO_LAUNCH:
            xy = (0.0, 0.0)
        elif has_pos:
            xy = geo.to_local(it.lat, it.lon, lat0, lon0)
        else:
            xy = last_xy
        kind = {
            NAV_TAKEOFF: "takeoff",
            NAV_WAYPOINT: "waypoint",
            NAV_LOITER_TIME: "loiter",
            NAV_RETURN_TO_LAUNCH: "rtl",
            NAV_LAND: "land",
        }[it.command]
        hold = it.params[0] if kind in ("waypoint", "loiter") else 0.0
        steps.append(
            Step(
                kind,
                it.seq,
                xy[0],
                xy[1],
                it.alt_m,
                max(hold, 0.0) if math.isfinite(hold) else 0.0,
                speed,
                just,
            )
        )
        last_xy = xy
        just = False
    if not steps or steps[0].kind != "takeoff":
        raise MissionReadError(f"{mission.source}: the mission must start with a take-off")
    return steps
