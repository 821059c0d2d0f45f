"""The problem's model: frozen dataclasses in SI units, validated when built (:mod:`.checks`),
and the JSON document each writes (its fields in declaration order, the position in the
problem's frame)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uavplan import geo
from uavplan.bays import PayloadBay
from uavplan.errors import ProblemError
from uavplan.flight.spec import FlightSpec
from uavplan.power.models import KernelPowerModel
from uavplan.problem.checks import validate, validate_way_home
from uavplan.problem.limits import MAX_SPEED_LEVELS

_POSITION = {"local": ("x_m", "y_m"), "wgs84": ("lat", "lon")}
"""The position fields a problem file gives in each frame."""


def _json_fields(obj: Any, frame: str, *, omit_defaults: bool = False) -> dict[str, Any]:
    """A model dataclass as its JSON object, in field order: the position in ``frame`` (at
    the place of its first position field), every other field; with ``omit_defaults``, a
    field left at its default is not written."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        if f.name in ("x_m", "y_m", "lat", "lon"):
            if not out.keys() & set(_POSITION[frame]):
                out.update((k, getattr(obj, k)) for k in _POSITION[frame])
            continue
        value = getattr(obj, f.name)
        if omit_defaults and f.default is not dataclasses.MISSING and value == f.default:
            continue
        out[f.name] = value
    return out


@dataclass(frozen=True)
class Waypoint:
    """A place a user application asked the drone to visit.

    Attributes
    ----------
    id: unique name.
    x_m, y_m: position east and north of the depot, metres.
    payload_kg: parcel mass dropped here (kg); negative: a parcel of that mass picked up.
    deadline_s: latest arrival, seconds after departure from the depot (with a start state:
        on the clock of the start's ``time_s``; a deadline already passed is a miss).
    app: the user application that asked for the visit.
    service_s: hover time at the waypoint, seconds (costs hover energy).
    lat, lon: WGS84 position (degrees) when the problem was given in WGS84.
    bay: the payload bay its parcel sits in (:mod:`uavplan.bays`), if the problem lists bays.
    """

    id: str
    x_m: float
    y_m: float
    payload_kg: float
    deadline_s: float
    app: str
    service_s: float = 0.0
    lat: float | None = None
    lon: float | None = None
    bay: str | None = None


@dataclass(frozen=True)
class Depot:
    """Where the drone departs and returns: local origin (x_m = y_m = 0 unless given)."""

    x_m: float = 0.0
    y_m: float = 0.0
    lat: float | None = None
    lon: float | None = None


@dataclass(frozen=True)
class Start:
    """Where, when and in what state the plan begins when it does not depart the depot.

    Attributes
    ----------
    x_m, y_m: position east and north of the depot, metres.
    time_s: the clock at the start, seconds (the clock the waypoints' deadlines use).
    carried_kg: parcels on board (kg) that no waypoint of the problem drops: a cancelled
        delivery's parcel or one picked up earlier; they stay on board to the depot. Parcels
        of the problem's deliveries are on board as well and count in the mass separately.
    energy_wh: battery energy left at the start (Wh); replaces capacity x initial charge.
    lat, lon: WGS84 position (degrees) when the problem is in WGS84.
    """

    x_m: float
    y_m: float
    time_s: float = 0.0
    carried_kg: float = 0.0
    energy_wh: float = field(kw_only=True)
    lat: float | None = None
    lon: float | None = None


@dataclass(frozen=True)
class Drone:
    """The resolved vehicle: a profile with a problem's overrides applied.

    Attributes
    ----------
    profile: the profile it came from: a shipped profile's name, or the path of a profile
        JSON file as given (then the file's own ``name`` is not used, so that it cannot be
        taken for a shipped profile).
    empty_mass_kg: mass without parcels (kg).
    max_takeoff_mass_kg: most total mass it may carry aloft (kg).
    battery_wh: battery capacity (Wh).
    initial_charge: state of charge at departure (fraction of capacity, 0..1).
    reserve_wh: energy that must remain on landing (the paper's e_min), Wh.
    v_min_ms, v_max_ms, speed_step_ms: cruise speed range and its quantization (m/s).
    power: the power model, set to this drone's empty mass (the physics model charges
        the drag of the mass above it as parcels).
    """

    profile: str
    empty_mass_kg: float
    max_takeoff_mass_kg: float
    battery_wh: float
    initial_charge: float
    reserve_wh: float
    v_min_ms: float
    v_max_ms: float
    speed_step_ms: float
    power: KernelPowerModel = field(repr=False)

    def __post_init__(self) -> None:
        # the power model judges parcels against this drone's empty mass, overridden or not
        object.__setattr__(self, "power", self.power.with_empty_mass(self.empty_mass_kg))

    @property
    def energy_budget_wh(self) -> float:
        """Energy the plan may use (Wh): charge at departure minus the reserve."""
        return self.battery_wh * self.initial_charge - self.reserve_wh

    @property
    def speed_levels_ms(self) -> NDArray[np.float64]:
        """The quantized cruise speeds (m/s): v_min to v_max by the step, v_max included.

        Raises :class:`ProblemError` when there would be more than :data:`MAX_SPEED_LEVELS`
        (counted before any array is built)."""
        if not self.speed_step_ms > 0:
            raise ProblemError(f"drone.speed_step_ms: must be > 0 m/s, got {self.speed_step_ms:g}")
        steps = (self.v_max_ms - self.v_min_ms) / self.speed_step_ms
        if not steps < MAX_SPEED_LEVELS - 1e-9:  # also NaN and inf
            raise ProblemError(
                f"drone.speed_step_ms: more than {MAX_SPEED_LEVELS} speed levels; use a coarser"
                " step"
            )
        n = math.floor(steps + 1e-9)
        levels = self.v_min_ms + self.speed_step_ms * np.arange(n + 1)
        if self.v_max_ms - levels[-1] > 1e-9:
            levels = np.append(levels, self.v_max_ms)
        out: NDArray[np.float64] = np.round(levels, 9).astype(np.float64)
        out.setflags(write=False)
        return out


@dataclass(frozen=True)
class Problem:
    """A depot, the waypoints to visit, the drone, and optionally a start state.

    Immutable; validated when built. ``frame`` is ``"wgs84"`` when positions were given as
    latitude/longitude, ``"local"`` for x_m/y_m. ``distances_m`` is the (n+1) x (n+1) matrix
    of straight-line distances (m), index 0 the depot and i the i-th waypoint (read-only).
    ``leg_distances_m`` is the matrix the plan's legs fly (m, read-only): the same, except
    that row 0 holds the distances *from the start position* (``[0, 0]`` is start to depot)
    while column 0 keeps the distances *to the depot*; without a start state it is
    ``distances_m`` itself.
    ``payload_bays`` lists the drone's payload bays (:mod:`uavplan.bays`), empty if the
    problem gives none. ``timing`` is ``cruise`` (the paper's ``l / V``; the default) or
    ``flight`` (legs, stops, take-off and landing as the autopilot of ``flight`` flies them,
    :mod:`uavplan.flight.spec`).
    """

    name: str
    depot: Depot
    waypoints: tuple[Waypoint, ...]
    drone: Drone
    frame: str = "local"
    payload_bays: tuple[PayloadBay, ...] = ()
    timing: str = "cruise"
    flight: FlightSpec | None = None
    start: Start | None = None
    distances_m: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    leg_distances_m: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        validate(self)
        xy = np.array(
            [[self.depot.x_m, self.depot.y_m]] + [[w.x_m, w.y_m] for w in self.waypoints],
            dtype=np.float64,
        )
        dist = geo.distance_matrix_m(xy)
        object.__setattr__(self, "distances_m", dist)
        legs = dist
        if self.start is not None:
            with_start = geo.distance_matrix_m(
                np.vstack([np.array([[self.start.x_m, self.start.y_m]]), xy])
            )
            legs = dist.copy()
            legs[0, :] = with_start[0, 1:]
            legs.setflags(write=False)
        object.__setattr__(self, "leg_distances_m", legs)
        if self.start is not None or (self.timing == "flight" and self.flight is not None):
            validate_way_home(self)

    @property
    def n(self) -> int:
        """Number of waypoints."""
        return len(self.waypoints)

    @property
    def takeoff_mass_kg(self) -> float:
        """Mass at the start of the plan (kg): empty mass plus every parcel to drop (the
        paper's q_0, without its pickups: a parcel to pick up is not on board at departure),
        plus the start state's ``carried_kg``."""
        m = self.drone.empty_mass_kg + sum(max(w.payload_kg, 0.0) for w in self.waypoints)
        if self.start is not None:
            m = m + self.start.carried_kg
        return m

    @property
    def start_time_s(self) -> float:
        """The clock at the start of the plan (s): 0 at departure from the depot."""
        return self.start.time_s if self.start is not None else 0.0

    @property
    def start_energy_wh(self) -> float:
        """Battery energy at the start of the plan (Wh): capacity x initial charge, or the
        start state's ``energy_wh``."""
        if self.start is not None:
            return self.start.energy_wh
        return self.drone.battery_wh * self.drone.initial_charge

    @property
    def energy_budget_wh(self) -> float:
        """Energy the plan may use (Wh): energy at the start minus the reserve."""
        if self.start is None:
            return self.drone.energy_budget_wh
        return self.start.energy_wh - self.drone.reserve_wh

    @property
    def apps(self) -> tuple[str, ...]:
        """The user applications, in order of first appearance."""
        return tuple(dict.fromkeys(w.app for w in self.waypoints))

    def replace(self, **changes: Any) -> Problem:
        """A copy with fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The problem as the JSON document :func:`load_problem` reads: each object's
        fields in the order its dataclass declares them."""
        d = self.drone
        drone = {f.name: getattr(d, f.name) for f in dataclasses.fields(d) if f.name != "power"}
        frame = self.frame
        doc: dict[str, Any] = {
            "name": self.name,
            "depot": _json_fields(self.depot, frame),
            "waypoints": [_json_fields(w, frame, omit_defaults=True) for w in self.waypoints],
            "drone": drone,
        }
        if self.payload_bays:
            doc["payload_bays"] = [b.to_dict() for b in self.payload_bays]
        if self.timing != "cruise":
            doc["timing"] = self.timing
        if self.flight is not None:
            doc["flight"] = self.flight.to_dict()
        if self.start is not None:
            doc["start"] = _json_fields(self.start, frame)
        return doc
