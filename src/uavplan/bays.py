"""Payload bays: where each parcel sits on the drone and how it is released.

A problem may list its drone's bays (``payload_bays``) and give each delivery the bay its
parcel sits in (waypoint ``bay``), so that a mission releases only that parcel at that stop::

    "payload_bays": [
        {"id": "front", "servo": 9, "pwm": 1900},
        {"id": "rear", "gripper": 2}
    ]

A servo bay opens with ``DO_SET_SERVO`` (output channel, PWM in microseconds); a gripper bay
with ``DO_GRIPPER`` release on that gripper instance (1-based). Each bay holds one parcel.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from uavplan.errors import UavplanError

_KEYS = {"id", "servo", "pwm", "gripper"}


class BayError(UavplanError, ValueError):
    """Invalid bay data: one line naming the field."""


@dataclass(frozen=True)
class PayloadBay:
    """One bay: ``kind`` ``servo`` (``channel``, ``pwm`` us) or ``gripper`` (``gripper``)."""

    id: str
    kind: str
    channel: int = 0
    pwm: int = 0
    gripper: int = 0

    def to_dict(self) -> dict[str, Any]:
        """The JSON form of the problem file."""
        if self.kind == "servo":
            return {"id": self.id, "servo": self.channel, "pwm": self.pwm}
        return {"id": self.id, "gripper": self.gripper}


def _int(obj: Mapping[str, Any], key: str, where: str, lo: int, hi: int) -> int:
    x = obj[key]
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        raise BayError(f"{where}.{key}: must be a whole number, got {x!r}")
    if int(x) != x or not lo <= int(x) <= hi:
        raise BayError(f"{where}.{key}: must be a whole number in [{lo}, {hi}], got {x!r}")
    return int(x)


def bays_from_json(data: Any) -> tuple[PayloadBay, ...]:
    """Bays from the problem file's ``payload_bays`` list."""
    if not isinstance(data, list):
        raise BayError("payload_bays: must be a list")
    out: list[PayloadBay] = []
    seen: set[str] = set()
    for i, raw in enumerate(data):
        where = f"payload_bays[{i}]"
        if not isinstance(raw, Mapping):
            raise BayError(f"{where}: must be an object")
        unknown = sorted(set(raw) - _KEYS)
        if unknown:
            raise BayError(f"{where}.{unknown[0]}: unknown field")
        bid = raw.get("id")
        if not isinstance(bid, str) or not bid:
            raise BayError(f"{where}.id: must be a non-empty string, got {bid!r}")
        if bid in seen:
            raise BayError(f"{where}.id: duplicate bay {bid!r}")
        seen.add(bid)
        if "servo" in raw and "gripper" in raw:
            raise BayError(f"{where}: give either servo (with pwm) or gripper, not both")
        if "servo" in raw:
            if "pwm" not in raw:
                raise BayError(f"{where}.pwm: missing (the servo's release PWM, us)")
            out.append(
                PayloadBay(
                    bid,
                    "servo",
                    channel=_int(raw, "servo", where, 1, 32),
                    pwm=_int(raw, "pwm", where, 800, 2200),
                )
            )
        elif "gripper" in raw:
            if "pwm" in raw:
                raise BayError(f"{where}.pwm: only for a servo bay")
            out.append(PayloadBay(bid, "gripper", gripper=_int(raw, "gripper", where, 1, 255)))
        else:
            raise BayError(f"{where}: needs servo (with pwm) or gripper")
    return tuple(out)


def check_bay_refs(bays: Sequence[PayloadBay], refs: Sequence[tuple[str, str | None]]) -> None:
    """Every waypoint's ``bay`` (id, bay) names a listed bay."""
    known = {b.id for b in bays}
    for i, (wid, bay) in enumerate(refs):
        if bay is not None and bay not in known:
            names = ", ".join(sorted(known)) or "none listed in payload_bays"
            raise BayError(f"waypoints[{i}].bay: unknown bay {bay!r} at {wid!r} (bays: {names})")
