"""QGC WPL 110 text missions, as MAVProxy and pymavlink's ``mavwp.MAVWPLoader`` read them.

Header ``QGC WPL 110``, then one tab-separated line per item: seq, current, frame, command,
param1..4, latitude (deg), longitude (deg), altitude (m), autocontinue. Line 0 is home (the
depot, frame GLOBAL, altitude above sea level), as ArduPilot numbers missions: a WPL file is
an ArduPilot mission (the hover rounded up to whole seconds), never written for PX4; the
mission items of :func:`uavplan.formats.mavlink_items.mission_items` follow from seq 1, in the
float frame ``GLOBAL_RELATIVE_ALT`` (3).
"""

from __future__ import annotations

import math

from uavplan.formats.mavlink_items import (
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    MissionItem,
    home_item,
    mission_items,
)
from uavplan.formats.mission import MissionOptions, wgs84_positions
from uavplan.schedule import Plan

HEADER = "QGC WPL 110"


def _num(x: float) -> str:
    if math.isnan(x):
        return "nan"
    return f"{x:.8f}".rstrip("0").rstrip(".") if x != int(x) else f"{int(x)}"


def item_line(item: MissionItem) -> str:
    """One WPL line of an item (positions in degrees, 7 decimals as the int form holds)."""
    frame = (
        MAV_FRAME_GLOBAL_RELATIVE_ALT
        if item.frame == MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
        else item.frame
    )
    if item.is_position or item.seq == 0:
        x, y = f"{item.x / 1e7:.7f}", f"{item.y / 1e7:.7f}"
    else:
        x, y = _num(float(item.x)), _num(float(item.y))
    fields = [
        str(item.seq),
        str(item.current),
        str(frame),
        str(item.command),
        *(_num(p) for p in (item.param1, item.param2, item.param3, item.param4)),
        x,
        y,
        _num(item.z),
        str(item.autocontinue),
    ]
    return "\t".join(fields)


def to_wpl_text(plan: Plan, options: MissionOptions) -> str:
    """The WPL 110 text of ``plan``: home at seq 0, then the mission from seq 1 (ArduPilot's
    mission; ``options.firmware`` px4 is refused)."""
    options = options.for_plan(plan, "wpl")
    pos = wgs84_positions(plan, options.origin, "a WPL mission")
    items = mission_items(plan, options, pos)
    home = home_item(pos, options)
    lines = [HEADER, item_line(home)]
    for it in items:
        lines.append(
            item_line(
                MissionItem(
                    it.seq + 1,
                    it.frame,
                    it.command,
                    it.current,
                    it.autocontinue,
                    it.param1,
                    it.param2,
                    it.param3,
                    it.param4,
                    it.x,
                    it.y,
                    it.z,
                    it.mission_type,
                )
            )
        )
    return "\n".join(lines) + "\n"
