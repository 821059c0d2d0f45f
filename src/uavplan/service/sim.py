"""The simulated vehicle (``[autopilot] connection = "sim"``): a MAVLink autopilot built on
MAVSDK's server plugins (``mission_raw_server``, ``telemetry_server``, ``action_server``).

It accepts a mission upload, and once armed in mission mode flies the items in order at the
commanded speeds (``DO_CHANGE_SPEED``), in straight lines, in scaled time (``sim_speedup``
simulated seconds per wall second). Energy comes from the drone's own power model at the mass
it carries (told by :meth:`SimVehicle.load`, as the crew loading the parcels would know it):
``power_w(mass, v)`` while cruising, ``hover_power_w(mass)`` while climbing, holding and
descending. It publishes position, battery (charge as a fraction, as MAVSDK's server does;
it cannot publish current or consumed energy) and mission progress
(``set_current_item_complete`` -> ``MISSION_ITEM_REACHED`` / ``MISSION_CURRENT``), and disarms
on landing after the return.

Differences from the planner's evaluator, on purpose: take-off and landing take
``altitude / climb_ms`` seconds each (the evaluator counts neither), so arrivals fall a few
seconds after the predicted ones.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import threading
import time
from collections.abc import Sequence
from typing import Any

from uavplan import geo
from uavplan.formats.mavlink_items import (
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_LOITER_TIME,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
)
from uavplan.service.clock import Clock
from uavplan.service.config import Config

log = logging.getLogger("uavplan.service.sim")

TICK_WALL_S = 0.02
"""Wall seconds between simulation steps and telemetry messages."""
CELLS = 4
"""Cells of the simulated battery (voltage only; the energy comes from the power model)."""


def _quiet_mavsdk() -> None:
    """Send MAVSDK's own log lines at WARN and above to Python logging, drop the rest."""
    from mavsdk import LogLevel, log_subscribe

    def handler(level: Any, message: str, file: str | None, line: int) -> bool:
        if level >= LogLevel.WARN:
            log.warning("mavsdk: %s", message)
        return True

    log_subscribe(handler)


class SimVehicle:
    """A simulated multirotor answering MAVLink on loopback."""

    def __init__(self, config: Config, clock: Clock, climb_ms: float = 5.0) -> None:
        self.drone = config.drone
        self.depot = config.depot
        self.speedup = clock.speedup
        self.climb_ms = climb_ms
        self.battery_wh = self.drone.battery_wh
        self._lock = threading.Lock()
        self.x_m = 0.0
        self.y_m = 0.0
        self.alt_m = 0.0
        self.speed_ms = self.drone.v_max_ms
        self.mass_kg = self.drone.empty_mass_kg
        self.energy_wh = 0.0
        self.armed = False
        self.mission_mode = False
        self.items: list[Any] = []
        self.index = 0
        self.releases: list[float] = []
        self.generation = 0
        """Counts the missions received; an item of an older one is abandoned mid-way."""
        self._stop_k = 0
        self.log: list[tuple[str, float]] = []
        """(event, simulated seconds since take-off) for each item completed."""
        self._flying_t = 0.0
        self._running = False
        self._ready = threading.Event()
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None

    # -- control from the service's side ---------------------------------------------------

    def start(self, gcs_port: int, timeout_s: float = 15.0) -> None:
        """Start the vehicle, sending to the ground side on 127.0.0.1:``gcs_port``."""
        self._running = True
        self._thread = threading.Thread(
            target=lambda: asyncio.run(self._main(gcs_port)), name="sim-vehicle", daemon=True
        )
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise RuntimeError(f"sim: the simulated vehicle did not start ({self._error})")

    def stop(self) -> None:
        """Stop the vehicle (bounded: a few seconds at most)."""
        self._running = False
        if self._thread is not None:
            self._thread.join(5)

    def load(self, releases_kg: Sequence[float], in_flight: bool = False) -> None:
        """The parcels put on board: mass change (kg) at each stop in mission order. In
        flight (a mission replaced in the air) only the stops change: the mass on board is
        what it is."""
        with self._lock:
            self.releases = [float(r) for r in releases_kg]
            self._stop_k = 0
            if not in_flight:
                self.mass_kg = self.drone.empty_mass_kg + sum(max(r, 0.0) for r in self.releases)

    @property
    def charge(self) -> float:
        """State of charge (fraction 0..1)."""
        return max(0.0, 1.0 - self.energy_wh / self.battery_wh)

    def latlon(self) -> tuple[float, float]:
        """Current position (degrees)."""
        return geo.to_wgs84(self.x_m, self.y_m, self.depot[0], self.depot[1])

    # -- the vehicle ----------------------------------------------------------------------

    async def _main(self, gcs_port: int) -> None:
        from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
        from mavsdk.asyncio.plugins.action_server import (
            ActionServerAsync,
            AllowableFlightModes,
        )
        from mavsdk.asyncio.plugins.mission_raw_server import MissionRawServerAsync
        from mavsdk.asyncio.plugins.telemetry_server import TelemetryServerAsync

        try:
            _quiet_mavsdk()
            mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
            await mavsdk.add_any_connection(f"udpout://127.0.0.1:{gcs_port}")
            component = await mavsdk.server_component()
            self._mission = MissionRawServerAsync(component)
            self._action = ActionServerAsync(component)
            self._telemetry = TelemetryServerAsync(component)
            await self._action.set_armable(True, True)
            await self._action.set_disarmable(True, True)
            await self._action.set_allow_takeoff(True)
            await self._action.set_allowable_flight_modes(
                AllowableFlightModes(True, True, True, True, True, True, True)
            )
        except BaseException as exc:  # reported by start()
            self._error = exc
            return
        tasks = [
            asyncio.create_task(c())
            for c in (self._on_mission, self._on_current, self._on_arm, self._on_mode)
        ]
        tasks.append(asyncio.create_task(self._publish()))
        tasks.append(asyncio.create_task(self._fly()))
        self._ready.set()
        try:
            while self._running:
                await asyncio.sleep(0.05)
        finally:
            for t in tasks:
                t.cancel()
            for t in tasks:
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await t
            mavsdk.destroy()

    async def _on_mission(self) -> None:
        async for result, plan in self._mission.subscribe_incoming_mission():
            if int(result) != 1:  # SUCCESS
                continue
            with self._lock:
                self.items = list(plan.mission_items)
                self.index = 0
                self.generation += 1

    async def _on_current(self) -> None:
        async for item in self._mission.subscribe_current_item_changed():
            with self._lock:
                self.index = int(item.seq)

    async def _on_arm(self) -> None:
        async for _, arm in self._action.subscribe_arm_disarm():
            if bool(arm.arm) != self.armed:
                self.armed = bool(arm.arm)
                await self._action.set_armed_state(self.armed)

    async def _on_mode(self) -> None:
        from mavsdk.asyncio.plugins.action_server import FlightMode

        async for _, mode in self._action.subscribe_flight_mode_change():
            # any mode but the mission holds position (the service pauses with STABILIZED)
            self.mission_mode = mode == FlightMode.MISSION

    async def _publish(self) -> None:
        from mavsdk.asyncio.plugins.telemetry_server import (
            Battery,
            Heading,
            LandedState,
            Position,
            VelocityNed,
            VtolState,
        )

        lat0, lon0 = self.depot
        await self._telemetry.publish_home(Position(lat0, lon0, 0.0, 0.0))
        n = 0
        while True:
            lat, lon = self.latlon()
            volts = CELLS * (3.5 + 0.7 * self.charge)
            battery = Battery(volts, self.charge)
            await self._telemetry.publish_position(
                Position(lat, lon, self.alt_m, self.alt_m), VelocityNed(0, 0, 0), Heading(0)
            )
            if n % 5 == 0:
                await self._telemetry.publish_sys_status(battery, True, True, True, True, True)
                await self._telemetry.publish_battery(battery)
                landed = LandedState.IN_AIR if self.alt_m > 0.1 else LandedState.ON_GROUND
                await self._telemetry.publish_extended_sys_state(VtolState.UNDEFINED, landed)
            n += 1
            await asyncio.sleep(0.1)

    async def _tick(self) -> float:
        """Let one tick pass; returns the simulated seconds it took (the wall time that really
        passed, scaled, so the vehicle keeps pace with the service's clock)."""
        before = time.monotonic()
        await asyncio.sleep(TICK_WALL_S)
        return (time.monotonic() - before) * self.speedup

    def _spend(self, power_w: float, seconds: float) -> None:
        self.energy_wh += power_w * seconds / 3600.0
        self._flying_t += seconds

    def _hover_w(self) -> float:
        return float(self.drone.power.hover_power_w(self.mass_kg))

    async def _held(self, gen: int) -> bool:
        """While paused (armed, not in mission mode) hover in place; False once the mission
        was replaced (the item in progress is abandoned)."""
        while self._running and self.armed and not self.mission_mode and gen == self.generation:
            dt = await self._tick()
            if self.alt_m > 0.1:
                self._spend(self._hover_w(), dt)
        return gen == self.generation

    async def _climb(self, to_alt_m: float) -> None:
        while abs(self.alt_m - to_alt_m) > 1e-6 and self._running:
            dt = await self._tick()
            used = min(dt, abs(to_alt_m - self.alt_m) / self.climb_ms)
            self._spend(self._hover_w(), used)
            dz = self.climb_ms * used
            self.alt_m = (
                min(to_alt_m, self.alt_m + dz)
                if to_alt_m > self.alt_m
                else max(to_alt_m, self.alt_m - dz)
            )

    async def _goto(self, x_m: float, y_m: float, gen: int = -1) -> None:
        while self._running:
            if gen >= 0 and not await self._held(gen):
                return
            dx, dy = x_m - self.x_m, y_m - self.y_m
            dist = math.hypot(dx, dy)
            if dist < 1e-6:
                return
            v = self.speed_ms
            dt = await self._tick()
            used = min(dt, dist / v)
            self._spend(float(self.drone.power.power_w(self.mass_kg, v)), used)
            step = min(dist, v * used)
            self.x_m += dx / dist * step
            self.y_m += dy / dist * step

    async def _hold(self, seconds: float, gen: int = -1) -> None:
        left = seconds
        while left > 1e-9 and self._running:
            if gen >= 0 and not await self._held(gen):
                return
            used = min(await self._tick(), left)
            self._spend(self._hover_w(), used)
            left -= used

    async def _fly(self) -> None:
        while self._running:
            with self._lock:
                ready = self.armed and self.mission_mode and self.index < len(self.items)
                item = self.items[self.index] if ready else None
                gen = self.generation
            if item is None:
                await asyncio.sleep(TICK_WALL_S)
                continue
            cmd = int(item.command)
            if cmd == MAV_CMD_NAV_TAKEOFF:
                self._flying_t = 0.0
                await self._climb(float(item.z))
            elif cmd == MAV_CMD_DO_CHANGE_SPEED:
                if item.param2 > 0:
                    self.speed_ms = float(item.param2)
            elif cmd == MAV_CMD_NAV_WAYPOINT and int(item.frame) != 0:
                x, y = geo.to_local(item.x / 1e7, item.y / 1e7, self.depot[0], self.depot[1])
                await self._goto(x, y, gen)
                if gen != self.generation:
                    continue
                self.log.append((f"arrive {item.seq}", self._flying_t))
                await self._hold(float(item.param1), gen)
                with self._lock:
                    if gen != self.generation:
                        continue
                    if self._stop_k < len(self.releases):
                        self.mass_kg -= self.releases[self._stop_k]
                    self._stop_k += 1
            elif cmd == MAV_CMD_NAV_LOITER_TIME:
                await self._hold(float(item.param1), gen)
            elif cmd == MAV_CMD_NAV_LAND:
                if item.x != 0 or item.y != 0:
                    x, y = geo.to_local(item.x / 1e7, item.y / 1e7, self.depot[0], self.depot[1])
                    await self._goto(x, y, gen)
                if gen != self.generation:
                    continue
                await self._climb(0.0)
            elif cmd == MAV_CMD_NAV_RETURN_TO_LAUNCH:
                await self._goto(0.0, 0.0, gen)
                if gen != self.generation:
                    continue
                await self._climb(0.0)
            with self._lock:
                if gen != self.generation:
                    continue  # replaced while this item flew: the new mission says what next
            self.log.append((f"done {item.seq}", self._flying_t))
            await self._mission.set_current_item_complete()
            with self._lock:
                # MAVSDK moves its current item on (and says so); follow it here too
                if gen == self.generation:
                    self.index = int(item.seq) + 1
                finished = self.index >= len(self.items)
            if finished:
                await self._climb(0.0)
                self.armed = False
                self.mission_mode = False
                await self._action.set_armed_state(False)
