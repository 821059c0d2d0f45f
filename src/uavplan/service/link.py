"""The autopilot link over MAVLink (pymavlink): telemetry in, mission upload and start out.

One reader thread receives everything and keeps :class:`~uavplan.service.vehicle.VehicleState`
current; the mission protocol and commands wait on queues the reader fills, so no call ever
blocks inside a receive callback.

Upload (MAVLink mission protocol): ``MISSION_COUNT``, then each ``MISSION_ITEM_INT`` the
vehicle asks for with ``MISSION_REQUEST_INT`` (or the older ``MISSION_REQUEST``), in whatever
order and as often as it asks, until ``MISSION_ACK``. A silent vehicle gets the last message
again after ``timeout_s``, at most ``retries`` times in a row. The upload succeeds only on
``MAV_MISSION_ACCEPTED`` after every item was sent; anything else is a
:class:`~uavplan.service.vehicle.LinkError` and the mission is not started.

Start, by firmware: ArduPilot GUIDED -> arm -> ``MAV_CMD_MISSION_START``; PX4 (and a generic
autopilot such as the simulated vehicle) ``DO_SET_MODE`` AUTO.MISSION -> arm. Each command
waits for its ``COMMAND_ACK`` (accepted) with the same timeout and retries.
"""

from __future__ import annotations

import contextlib
import os
import queue
import threading
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any, Protocol

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil

from uavplan.formats.mavlink_items import MissionItem
from uavplan.service.vehicle import LinkError, VehicleState

MAV_TYPE_GCS = 6
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_INVALID = 8
MAV_AUTOPILOT_PX4 = 12
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_MISSION_ACCEPTED = 0
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_IN_PROGRESS = 5
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_MISSION_START = 300
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
COPTER_MODE_AUTO = 3
COPTER_MODE_GUIDED = 4
COPTER_MODE_LOITER = 5
PX4_MAIN_AUTO = 4
PX4_SUB_LOITER = 3
PX4_SUB_MISSION = 4
PX4_MAIN_STABILIZED = 7
STREAMS_HZ = {
    33: 5.0,  # GLOBAL_POSITION_INT
    1: 2.0,  # SYS_STATUS
    147: 2.0,  # BATTERY_STATUS
    42: 5.0,  # MISSION_CURRENT
    245: 1.0,  # EXTENDED_SYS_STATE
    242: 0.5,  # HOME_POSITION
}
"""Message id -> rate (Hz) asked with MAV_CMD_SET_MESSAGE_INTERVAL (ArduPilot streams almost
nothing until asked)."""


class Loader(Protocol):
    """A vehicle that is told the parcel masses it carries (the simulated vehicle)."""

    def load(self, releases_kg: Sequence[float], in_flight: bool = False) -> None:
        """Mass change (kg) at each stop in mission order: + dropped, - picked up. In flight
        (a replaced mission) the mass on board stays as it is."""
        ...

    def stop(self) -> None:
        """Stop the vehicle."""
        ...


def pymavlink_address(url: str) -> tuple[str, int | None]:
    """A MAVSDK-style address -> (pymavlink device, baud).

    ``udpin://H:P`` -> ``udpin:H:P``; ``udpout://``, ``tcp://`` likewise;
    ``serial:///dev/ttyACM0:57600`` -> (``/dev/ttyACM0``, 57600).
    """
    scheme, sep, rest = url.partition("://")
    if not sep:
        return url, None
    if scheme == "serial":
        dev, _, baud = rest.rpartition(":")
        return dev, int(baud)
    return f"{scheme}:{rest}", None


class MavlinkLink:
    """The service's side of the link: a ground-control component (system 255)."""

    def __init__(
        self,
        url: str,
        *,
        firmware: str = "auto",
        timeout_s: float = 1.0,
        retries: int = 3,
        source_system: int = 255,
        source_component: int = 190,
    ) -> None:
        device, baud = pymavlink_address(url)
        kwargs: dict[str, Any] = {
            "source_system": source_system,
            "source_component": source_component,
            "autoreconnect": True,
        }
        if baud is not None:
            kwargs["baud"] = baud
        self._conn = mavutil.mavlink_connection(device, **kwargs)
        self._firmware_choice = firmware
        self.timeout_s = timeout_s
        self.retries = retries
        self._state = VehicleState()
        self._lock = threading.Lock()
        self._send_lock = threading.Lock()
        self._mission_q: queue.Queue[Any] = queue.Queue()
        self._ack_q: queue.Queue[Any] = queue.Queue()
        self._target: tuple[int, int] | None = None
        self._autopilot: int | None = None
        self._last_heartbeat = 0.0
        self._energy_wh = 0.0
        self._energy_t: float | None = None
        self._streams_asked = False
        self._sim: Loader | None = None
        self._running = True
        self._reader = threading.Thread(target=self._read, name="mavlink-reader", daemon=True)
        self._beater = threading.Thread(target=self._beat, name="mavlink-heartbeat", daemon=True)
        self._reader.start()
        self._beater.start()

    # -- plumbing ----------------------------------------------------------------------

    def local_port(self) -> int:
        """The UDP port this end listens on (for ``udpin`` addresses)."""
        port: int = self._conn.port.getsockname()[1]
        return port

    def attach(self, sim: Loader) -> None:
        """Tie a simulated vehicle to this link: it is told the parcel masses on dispatch and
        stopped with the link."""
        self._sim = sim

    def close(self) -> None:
        """Stop the threads and close the connection (and an attached simulated vehicle)."""
        self._running = False
        self._reader.join(2)
        self._beater.join(2)
        if self._sim is not None:
            self._sim.stop()
        with contextlib.suppress(Exception):
            self._conn.close()

    def _send(self, name: str, *args: Any) -> None:
        with self._send_lock:
            getattr(self._conn.mav, f"{name}_send")(*args)

    def _beat(self) -> None:
        while self._running:
            with contextlib.suppress(Exception):
                self._send("heartbeat", MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, 0)
            for _ in range(10):
                if not self._running:
                    return
                time.sleep(0.1)
            with self._lock:
                connected = time.monotonic() - self._last_heartbeat < 3.0
                self._state.connected = connected and self._target is not None

    def _read(self) -> None:
        while self._running:
            try:
                msg = self._conn.recv_match(blocking=True, timeout=0.1)
            except Exception:  # a closed socket at shutdown, a serial glitch
                time.sleep(0.05)
                continue
            if msg is None:
                continue
            with contextlib.suppress(Exception):
                self._handle(msg)

    def _for_me(self, msg: Any) -> bool:
        ts = getattr(msg, "target_system", 0)
        return ts in (0, self._conn.source_system)

    def _handle(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.type == MAV_TYPE_GCS or msg.autopilot == MAV_AUTOPILOT_INVALID:
                return
            with self._lock:
                first = self._target is None
                self._target = (msg.get_srcSystem(), msg.get_srcComponent())
                self._autopilot = msg.autopilot
                self._last_heartbeat = time.monotonic()
                self._state.connected = True
                self._state.armed = bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
                self._state.firmware = self._firmware_name(msg.autopilot)
                self._state.mode = str(msg.custom_mode)
            if first:
                self._ask_streams()
        elif kind == "GLOBAL_POSITION_INT":
            with self._lock:
                self._state.lat = msg.lat / 1e7
                self._state.lon = msg.lon / 1e7
                self._state.alt_m = msg.relative_alt / 1000.0
        elif kind == "SYS_STATUS":
            with self._lock:
                if msg.voltage_battery not in (0, 65535):
                    self._state.voltage_v = msg.voltage_battery / 1000.0
                if msg.current_battery >= 0:
                    self._state.current_a = msg.current_battery / 100.0
                    self._integrate()
                if msg.battery_remaining >= 0:
                    self._state.charge = msg.battery_remaining / 100.0
        elif kind == "BATTERY_STATUS":
            with self._lock:
                if msg.energy_consumed >= 0:  # hJ; PX4 sends -1
                    self._state.energy_used_wh = msg.energy_consumed * 100.0 / 3600.0
                if msg.battery_remaining >= 0:
                    self._state.charge = msg.battery_remaining / 100.0
        elif kind == "MISSION_CURRENT":
            with self._lock:
                self._state.mission_current = int(msg.seq)
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"):
            if self._for_me(msg) and getattr(msg, "mission_type", 0) == 0:
                self._mission_q.put(msg)
        elif kind == "COMMAND_ACK":
            if self._for_me(msg):
                self._ack_q.put(msg)

    def _integrate(self) -> None:
        """Energy used (Wh) from voltage x current where the autopilot reports no energy."""
        now = time.monotonic()
        v, i = self._state.voltage_v, self._state.current_a
        if self._energy_t is not None and v is not None and i is not None:
            self._energy_wh += v * i * (now - self._energy_t) / 3600.0
            self._state.energy_used_wh = self._energy_wh
        self._energy_t = now

    def _firmware_name(self, autopilot: int) -> str:
        if self._firmware_choice != "auto":
            return self._firmware_choice
        return "ardupilot" if autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA else "px4"

    def _ask_streams(self) -> None:
        for msg_id, hz in STREAMS_HZ.items():
            self._command(MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz, wait=False)

    # -- the Vehicle protocol -----------------------------------------------------------

    def state(self) -> VehicleState:
        """A copy of the latest telemetry."""
        with self._lock:
            return replace(self._state)

    def wait_connected(self, timeout_s: float) -> bool:
        """Wait for the autopilot's heartbeat; True once seen."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            with self._lock:
                if self._target is not None:
                    return True
            time.sleep(0.02)
        return False

    def firmware(self) -> str:
        """``ardupilot`` or ``px4`` (from the config, else the HEARTBEAT's autopilot)."""
        if self._firmware_choice != "auto":
            return self._firmware_choice
        self.wait_connected(3 * self.timeout_s)
        with self._lock:
            ap = self._autopilot
        return "ardupilot" if ap == MAV_AUTOPILOT_ARDUPILOTMEGA else "px4"

    def upload(self, items: Sequence[MissionItem]) -> float:
        """Upload ``items`` (seq 0..n-1, one current) whole; returns the time taken (ms)."""
        check_items(items)
        if not self.wait_connected(3 * self.timeout_s):
            raise LinkError("upload: no heartbeat from the autopilot")
        with self._lock:
            assert self._target is not None
            ts, tc = self._target
        while not self._mission_q.empty():
            self._mission_q.get_nowait()
        t0 = time.perf_counter()
        n = len(items)
        sent: set[int] = set()
        last: tuple[str, tuple[Any, ...]] = ("mission_count", (ts, tc, n, 0))
        self._send(last[0], *last[1])
        silent = 0
        hard_end = time.monotonic() + self.timeout_s * (2 * n + 4 * (self.retries + 1))
        while True:
            if time.monotonic() > hard_end:
                raise LinkError(f"upload: not finished in time ({len(sent)} of {n} items sent)")
            try:
                msg = self._mission_q.get(timeout=self.timeout_s)
            except queue.Empty:
                silent += 1
                if silent > self.retries:
                    raise LinkError(
                        f"upload: no answer from the autopilot after {self.retries} retries"
                        f" ({len(sent)} of {n} items sent)"
                    ) from None
                self._send(last[0], *last[1])
                continue
            silent = 0
            if msg.get_type() == "MISSION_ACK":
                if msg.type != MAV_MISSION_ACCEPTED:
                    raise LinkError(f"upload: refused by the autopilot ({_mission_result(msg)})")
                if len(sent) < n:
                    raise LinkError(
                        f"upload: acknowledged after only {len(sent)} of {n} items; not started"
                    )
                return (time.perf_counter() - t0) * 1e3
            seq = int(msg.seq)
            if not 0 <= seq < n:
                raise LinkError(f"upload: the autopilot asked for item {seq} of {n}")
            it = items[seq]
            last = (
                "mission_item_int",
                (
                    ts,
                    tc,
                    it.seq,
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
                    0,
                ),
            )
            self._send(last[0], *last[1])
            sent.add(seq)

    def _command(self, command: int, *params: float, wait: bool = True) -> None:
        with self._lock:
            target = self._target
        if target is None:
            raise LinkError("command: no autopilot")
        p = [*params, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0][:7]
        if not wait:
            self._send("command_long", target[0], target[1], command, 0, *p)
            return
        while not self._ack_q.empty():
            self._ack_q.get_nowait()
        for attempt in range(self.retries + 1):
            self._send("command_long", target[0], target[1], command, attempt, *p)
            end = time.monotonic() + self.timeout_s
            while time.monotonic() < end:
                try:
                    ack = self._ack_q.get(timeout=max(end - time.monotonic(), 0.001))
                except queue.Empty:
                    break
                if ack.command != command:
                    continue
                if ack.result == MAV_RESULT_ACCEPTED:
                    return
                if ack.result == MAV_RESULT_IN_PROGRESS:
                    end = time.monotonic() + self.timeout_s
                    continue
                raise LinkError(f"command {command}: refused (MAV_RESULT {ack.result})")
        raise LinkError(f"command {command}: no COMMAND_ACK after {self.retries} retries")

    def start(self) -> None:
        """Start the uploaded mission with the firmware's own sequence."""
        if self.firmware() == "ardupilot":
            self._command(MAV_CMD_DO_SET_MODE, 1, COPTER_MODE_GUIDED)
            self._command(MAV_CMD_COMPONENT_ARM_DISARM, 1)
            self._command(MAV_CMD_MISSION_START, 0, 0)
        else:
            self._command(MAV_CMD_DO_SET_MODE, 1, PX4_MAIN_AUTO, PX4_SUB_MISSION)
            self._command(MAV_CMD_COMPONENT_ARM_DISARM, 1)

    def fly(self, items: list[MissionItem], releases_kg: Sequence[float] = ()) -> float:
        """Upload (whole, or :class:`LinkError` and nothing started), load, start; returns
        the upload time (ms)."""
        ms = self.upload(items)
        if self._sim is not None:
            self._sim.load(releases_kg)
        self.start()
        return ms

    def pause(self) -> None:
        """Hold position: ArduPilot LOITER, PX4 AUTO.LOITER. A generic autopilot (such as
        the simulated vehicle: MAVSDK's server plugin takes only the manual, mission,
        stabilized and offboard modes) is taken out of mission mode to STABILIZED, where it
        holds."""
        with self._lock:
            autopilot = self._autopilot
        if self.firmware() == "ardupilot":
            self._command(MAV_CMD_DO_SET_MODE, 1, COPTER_MODE_LOITER)
        elif autopilot == MAV_AUTOPILOT_PX4 or self._firmware_choice == "px4":
            self._command(MAV_CMD_DO_SET_MODE, 1, PX4_MAIN_AUTO, PX4_SUB_LOITER)
        else:
            self._command(MAV_CMD_DO_SET_MODE, 1, PX4_MAIN_STABILIZED)

    def resume(self) -> None:
        """Fly the mission on: ArduPilot AUTO, PX4 AUTO.MISSION."""
        if self.firmware() == "ardupilot":
            self._command(MAV_CMD_DO_SET_MODE, 1, COPTER_MODE_AUTO)
        else:
            self._command(MAV_CMD_DO_SET_MODE, 1, PX4_MAIN_AUTO, PX4_SUB_MISSION)

    def set_current(self, seq: int) -> None:
        """Make item ``seq`` current (``MISSION_SET_CURRENT``) and wait until the vehicle
        says so in ``MISSION_CURRENT``; repeated after ``timeout_s``, at most ``retries``
        times, then :class:`~uavplan.service.vehicle.LinkError`."""
        with self._lock:
            target = self._target
        if target is None:
            raise LinkError("set current: no autopilot")
        for _ in range(self.retries + 1):
            with self._lock:
                self._state.mission_current = None
            self._send("mission_set_current", target[0], target[1], seq)
            end = time.monotonic() + self.timeout_s
            while time.monotonic() < end:
                with self._lock:
                    cur = self._state.mission_current
                if cur == seq:
                    return
                time.sleep(0.005)
        raise LinkError(f"set current: the autopilot did not make item {seq} current")

    def replace_mission(
        self, items: list[MissionItem], releases_kg: Sequence[float] = (), resume_seq: int = 0
    ) -> float:
        """Replace the mission in flight with the safe sequence: pause (LOITER) -> upload
        ``items`` whole -> make ``resume_seq`` current -> resume. A failed upload leaves the
        vehicle holding position (:class:`~uavplan.service.vehicle.LinkError`). Returns the
        whole sequence's time (ms)."""
        check_items(items)
        t0 = time.perf_counter()
        self.pause()
        self.upload(items)
        if self._sim is not None:
            self._sim.load(releases_kg, in_flight=True)
        self.set_current(resume_seq)
        self.resume()
        return (time.perf_counter() - t0) * 1e3

    def return_to_launch(self) -> None:
        """``MAV_CMD_NAV_RETURN_TO_LAUNCH``: the firmware's own return home."""
        self._command(MAV_CMD_NAV_RETURN_TO_LAUNCH)


def check_items(items: Sequence[MissionItem]) -> None:
    """Refuse a list that breaks MAVSDK's and the autopilots' rules: seq 0..n-1 in order, and
    exactly one item with current = 1."""
    if not items:
        raise LinkError("upload: no mission items")
    for i, it in enumerate(items):
        if it.seq != i:
            raise LinkError(f"upload: item {i} has seq {it.seq}; items must be numbered 0..n-1")
    current = sum(1 for it in items if it.current == 1)
    if current != 1:
        raise LinkError(f"upload: {current} items are current; exactly one must be")


def _mission_result(msg: Any) -> str:
    enum = mavutil.mavlink.enums.get("MAV_MISSION_RESULT", {})
    entry = enum.get(msg.type)
    return entry.name if entry is not None else f"MAV_MISSION_RESULT {msg.type}"
