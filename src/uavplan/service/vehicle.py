"""What the planner needs from an autopilot link: the telemetry it reads
(:class:`VehicleState`), the commands it sends (:class:`Vehicle`) and the error a link raises
(:class:`LinkError`). :mod:`uavplan.service.link` (MAVLink) and :mod:`uavplan.service.sim` (the
simulated vehicle) implement it."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from uavplan.formats.mavlink_items import MissionItem


@dataclass
class VehicleState:
    """The latest telemetry. Units: degrees, m, V, A, Wh; ``charge`` is a fraction 0..1."""

    connected: bool = False
    firmware: str | None = None
    lat: float | None = None
    lon: float | None = None
    alt_m: float | None = None
    charge: float | None = None
    voltage_v: float | None = None
    current_a: float | None = None
    energy_used_wh: float | None = None
    mission_current: int | None = None
    armed: bool = False
    mode: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return dict(self.__dict__)


class LinkError(RuntimeError):
    """The vehicle link failed (upload refused or timed out, command denied, no vehicle)."""


class Vehicle(Protocol):
    """What the planner needs from an autopilot link."""

    def state(self) -> VehicleState:
        """A copy of the latest telemetry."""
        ...

    def firmware(self) -> str:
        """Mission conventions to use: ``ardupilot`` (item 0 home) or ``px4`` (no home)."""
        ...

    def fly(self, items: list[MissionItem], releases_kg: Sequence[float] = ()) -> float:
        """Upload ``items`` (acknowledged whole, or :class:`LinkError`) and start the mission.
        ``releases_kg``: the parcel mass dropped (+) or picked up (-) at each stop, in order.
        Blocking; returns the upload time (ms)."""
        ...

    def pause(self) -> None:
        """Hold position (ArduPilot LOITER, PX4 AUTO.LOITER); :class:`LinkError` if refused."""
        ...

    def replace_mission(
        self, items: list[MissionItem], releases_kg: Sequence[float] = (), resume_seq: int = 0
    ) -> float:
        """In flight: pause -> upload ``items`` whole -> make ``resume_seq`` current ->
        resume (:class:`LinkError` on any failure). Blocking; returns the time taken (ms)."""
        ...

    def return_to_launch(self) -> None:
        """Command the firmware's return home (:class:`LinkError` if refused)."""
        ...

    def close(self) -> None:
        """Stop the link."""
        ...
