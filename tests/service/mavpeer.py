"""A small vehicle-side MAVLink peer (pymavlink) that injects faults into the mission
protocol: used only by the tests of the service's upload."""

from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass, field
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil

MAV_AUTOPILOT_PX4 = 12
MAV_AUTOPILOT_ARDUPILOTMEGA = 3


@dataclass
class Faults:
    """What goes wrong. ``drop``: seqs whose first request is lost (re-asked later, as a
    vehicle does after its own timeout); ``repeat``: seqs asked twice; ``order``: the order
    to ask in; ``nack_at``: answer this seq with MAV_MISSION_ERROR; ``silent``: never
    answer the upload; ``early_ack``: accept after this many items."""

    drop: set[int] = field(default_factory=set)
    repeat: set[int] = field(default_factory=set)
    order: list[int] | None = None
    nack_at: int | None = None
    silent: bool = False
    early_ack: int | None = None
    re_ask_s: float = 0.3


class FaultyVehicle:
    """Answers on a UDP port of 127.0.0.1 as system 1, component 1 (an autopilot)."""

    def __init__(self, faults: Faults, autopilot: int = MAV_AUTOPILOT_PX4) -> None:
        self.faults = faults
        self.autopilot = autopilot
        self.conn = mavutil.mavlink_connection(
            "udpin:127.0.0.1:0", source_system=1, source_component=1
        )
        self.port: int = self.conn.port.getsockname()[1]
        self.items: dict[int, Any] = {}
        self.count = 0
        self.commands: list[tuple[int, float, float, float]] = []
        self.timeline: list[str] = []
        """Commands (but stream intervals), completed uploads and set-current, in order."""
        self.accepted = False
        self._running = True
        self._asked: list[int] = []
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._running = False
        self._thread.join(3)
        self.conn.close()

    def _ask(self, seq: int) -> None:
        self.conn.mav.mission_request_int_send(255, 190, seq, 0)

    def _run(self) -> None:
        last_hb = 0.0
        pending: list[tuple[float, int]] = []
        plan: list[int] = []
        while self._running:
            now = time.monotonic()
            if now - last_hb > 0.2 and self.conn.clients:
                self.conn.mav.heartbeat_send(2, self.autopilot, 0, 0, 0)
                last_hb = now
            for due, seq in list(pending):
                if now >= due:
                    pending.remove((due, seq))
                    self._ask(seq)
            msg = self.conn.recv_match(blocking=True, timeout=0.02)
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "MISSION_COUNT":
                self.count = msg.count
                self.items.clear()
                if self.faults.silent:
                    continue
                plan = list(self.faults.order or range(msg.count))
                self._next(plan, pending)
            elif kind == "MISSION_ITEM_INT":
                self.items[msg.seq] = msg
                if self.faults.silent:
                    continue
                if self.faults.nack_at is not None and msg.seq == self.faults.nack_at:
                    self.conn.mav.mission_ack_send(255, 190, 1, 0)  # MAV_MISSION_ERROR
                    continue
                if self.faults.early_ack is not None and len(self.items) >= self.faults.early_ack:
                    self.conn.mav.mission_ack_send(255, 190, 0, 0)
                    continue
                if msg.seq in self.faults.repeat:
                    self.faults.repeat.discard(msg.seq)
                    self._ask(msg.seq)
                    continue
                if plan:
                    self._next(plan, pending)
                elif len(self.items) == self.count:
                    self.accepted = True
                    self.timeline.append(f"upload {self.count}")
                    self.conn.mav.mission_ack_send(255, 190, 0, 0)
            elif kind == "COMMAND_LONG":
                self.commands.append((msg.command, msg.param1, msg.param2, msg.param3))
                if msg.command != 511:
                    self.timeline.append(f"command {msg.command} {msg.param2:g}")
                self.conn.mav.command_ack_send(msg.command, 0)
            elif kind == "MISSION_SET_CURRENT":
                self.timeline.append(f"current {msg.seq}")
                self.conn.mav.mission_current_send(msg.seq)

    def _next(self, plan: list[int], pending: list[tuple[float, int]]) -> None:
        seq = plan.pop(0)
        if seq in self.faults.drop:
            self.faults.drop.discard(seq)
            pending.append((time.monotonic() + self.faults.re_ask_s, seq))
            return
        self._ask(seq)

    def started(self) -> bool:
        """True when any mode change, arm or mission start reached the vehicle."""
        return any(c[0] in (176, 300, 400) for c in self.commands)
