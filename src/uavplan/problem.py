"""The planning problem: depot, waypoints and drone, immutable and validated, in SI units.

A :class:`Problem` is built once from validated data and never changes; variants come from
:meth:`Problem.replace`. Positions are held in a local East-North frame (metres) about the
depot; problems given in WGS84 keep the depot's latitude and longitude to map back.

A problem may carry a :class:`Start` state: the plan then begins in flight (a replan) at a
position other than the depot, at a clock time, with parcels and energy on board, instead of
departing the depot at t = 0 with a charged battery.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uavplan import geo
from uavplan.bays import BayError, PayloadBay, bays_from_json, check_bay_refs
from uavplan.errors import (
    ProblemError,  # also importable from here, its former home
    ProfileError,
)
from uavplan.flight.errors import FlightError
from uavplan.flight.spec import TIMINGS, FlightSpec, spec_from_json
from uavplan.jsonio import as_finite, read_json
from uavplan.power.kernel import max_speed_at, power_at
from uavplan.power.models import KernelPowerModel
from uavplan.power.profiles import MIN_SPEED_MS, load_profile
from uavplan.tolerances import MASS_TOL_KG, SPEED_TOL_MS

MAX_SPEED_LEVELS = 64
"""Most speed levels a drone may have (v_min to v_max by the step)."""
COORD_LIMIT_M = 1e7
"""Largest local coordinate (m) a problem file may give, east or north."""
OFFSET_LIMIT_M = 5e7
"""Largest east or north offset (m) of a waypoint from the depot (above the Earth's
circumference, so any WGS84 position fits)."""
NUMBER_LIMIT = 1e12
"""Largest magnitude of any number in a problem (in its unit: kg, s, Wh, m/s, ...), so that
every time, mass and energy computed from it stays finite."""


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
    energy_wh: float
    time_s: float = 0.0
    carried_kg: float = 0.0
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
    ``distances_m`` itself. ``payload_bays`` lists the drone's payload bays
    (:mod:`uavplan.bays`), empty if the problem gives none. ``timing`` is ``cruise`` (the
    paper's ``l / V``; the default) or ``flight`` (legs, stops, take-off and landing as the
    autopilot of ``flight`` flies them, :mod:`uavplan.flight.spec`). ``start`` is the state
    the plan begins in when it does not depart the depot (:class:`Start`).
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
        if self.start is not None:
            _validate_way_home(self)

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
        """The problem as the JSON document :func:`load_problem` reads."""
        d = self.drone
        drone: dict[str, Any] = {
            "profile": d.profile,
            "empty_mass_kg": d.empty_mass_kg,
            "max_takeoff_mass_kg": d.max_takeoff_mass_kg,
            "battery_wh": d.battery_wh,
            "initial_charge": d.initial_charge,
            "reserve_wh": d.reserve_wh,
            "v_min_ms": d.v_min_ms,
            "v_max_ms": d.v_max_ms,
            "speed_step_ms": d.speed_step_ms,
        }
        wgs = self.frame == "wgs84"
        depot = (
            {"lat": self.depot.lat, "lon": self.depot.lon}
            if wgs
            else {"x_m": self.depot.x_m, "y_m": self.depot.y_m}
        )
        wps = []
        for w in self.waypoints:
            pos = {"lat": w.lat, "lon": w.lon} if wgs else {"x_m": w.x_m, "y_m": w.y_m}
            item: dict[str, Any] = {
                "id": w.id,
                **pos,
                "payload_kg": w.payload_kg,
                "deadline_s": w.deadline_s,
                "app": w.app,
            }
            if w.service_s:
                item["service_s"] = w.service_s
            if w.bay is not None:
                item["bay"] = w.bay
            wps.append(item)
        doc: dict[str, Any] = {"name": self.name, "depot": depot, "waypoints": wps, "drone": drone}
        if self.payload_bays:
            doc["payload_bays"] = [b.to_dict() for b in self.payload_bays]
        if self.timing != "cruise":
            doc["timing"] = self.timing
        if self.flight is not None:
            doc["flight"] = self.flight.to_dict()
        if self.start is not None:
            st = self.start
            doc["start"] = {
                **({"lat": st.lat, "lon": st.lon} if wgs else {"x_m": st.x_m, "y_m": st.y_m}),
                "time_s": st.time_s,
                "carried_kg": st.carried_kg,
                "energy_wh": st.energy_wh,
            }
        return doc


# ---------------------------------------------------------------------------------------
# Validation of a built problem (anything that reaches a solver has passed this).


def validate(problem: Problem) -> None:
    """Raise :class:`ProblemError` if the problem cannot be planned as given."""
    d = problem.drone
    if not problem.waypoints:
        raise ProblemError("waypoints: the list is empty; give at least one waypoint")
    _check_text(problem.name, "name", blank_ok=True)
    seen: set[str] = set()
    for i, w in enumerate(problem.waypoints):
        where = f"waypoints[{i}]"
        _check_id(w.id, f"{where}.id")
        if w.id in seen:
            raise ProblemError(f"{where}.id: duplicate id {w.id!r}")
        if w.id == "depot":
            raise ProblemError(f"{where}.id: 'depot' is reserved for the depot")
        if w.id == "start" and problem.start is not None:
            raise ProblemError(f"{where}.id: 'start' is reserved for the start position")
        seen.add(w.id)
        for name in ("x_m", "y_m", "payload_kg", "deadline_s", "service_s"):
            _finite(getattr(w, name), f"{where}.{name}")
        for name in ("x_m", "y_m"):
            if abs(getattr(w, name)) > OFFSET_LIMIT_M:
                raise ProblemError(
                    f"{where}.{name}: {getattr(w, name):g} m from the depot is beyond the"
                    f" {OFFSET_LIMIT_M:g} m limit"
                )
        if w.deadline_s < 0:
            raise ProblemError(f"{where}.deadline_s: must be >= 0 seconds, got {w.deadline_s:g}")
        if w.service_s < 0:
            raise ProblemError(f"{where}.service_s: must be >= 0 seconds, got {w.service_s:g}")
        _check_text(w.app, f"{where}.app")
    try:
        check_bay_refs(problem.payload_bays, [(w.id, w.bay) for w in problem.waypoints])
    except BayError as exc:
        raise ProblemError(str(exc)) from None
    if problem.timing not in TIMINGS:
        raise ProblemError(f"timing: unknown {problem.timing!r} (known: {', '.join(TIMINGS)})")
    if problem.timing == "flight" and problem.flight is None:
        raise ProblemError(
            "flight: missing; flight timing needs the autopilot, e.g."
            ' "flight": {"firmware": "ardupilot"}'
        )
    for name in (
        "empty_mass_kg",
        "max_takeoff_mass_kg",
        "battery_wh",
        "initial_charge",
        "reserve_wh",
        "v_min_ms",
        "v_max_ms",
        "speed_step_ms",
    ):
        _finite(getattr(d, name), f"drone.{name}")
    if d.empty_mass_kg <= 0:
        raise ProblemError(f"drone.empty_mass_kg: must be > 0 kg, got {d.empty_mass_kg:g}")
    if d.battery_wh <= 0:
        raise ProblemError(f"drone.battery_wh: must be > 0 Wh, got {d.battery_wh:g}")
    if not 0 < d.initial_charge <= 1:
        raise ProblemError(f"drone.initial_charge: must be in (0, 1], got {d.initial_charge:g}")
    if d.reserve_wh < 0:
        raise ProblemError(f"drone.reserve_wh: must be >= 0 Wh, got {d.reserve_wh:g}")
    if problem.start is not None:
        _validate_start(problem)
    elif d.energy_budget_wh <= 0:
        raise ProblemError(
            "drone.initial_charge: the charge at departure"
            f" ({d.battery_wh * d.initial_charge:.2f} Wh)"
            f" does not exceed the reserve ({d.reserve_wh:.2f} Wh); the drone cannot fly"
        )
    if d.v_min_ms < MIN_SPEED_MS:
        raise ProblemError(f"drone.v_min_ms: must be >= {MIN_SPEED_MS:g} m/s, got {d.v_min_ms:g}")
    if d.v_min_ms > d.v_max_ms:
        raise ProblemError(
            f"drone.v_min_ms: {d.v_min_ms:g} m/s exceeds v_max_ms {d.v_max_ms:g} m/s"
        )
    if d.speed_step_ms <= 0:
        raise ProblemError(f"drone.speed_step_ms: must be > 0 m/s, got {d.speed_step_ms:g}")
    vehicle_max = float(d.power.max_speed_ms(d.empty_mass_kg))
    if d.v_max_ms > vehicle_max + 1e-9:
        raise ProblemError(
            f"drone.v_max_ms: {d.v_max_ms:g} m/s is above what profile {d.profile!r} allows"
            f" ({vehicle_max:.2f} m/s, its thrust-limited maximum)"
        )
    if d.speed_levels_ms.size > 64:
        raise ProblemError("drone.speed_step_ms: more than 64 speed levels; use a coarser step")
    if d.max_takeoff_mass_kg < d.empty_mass_kg:
        raise ProblemError("drone.max_takeoff_mass_kg: is below the empty mass")
    takeoff = problem.takeoff_mass_kg
    carried = problem.start.carried_kg if problem.start is not None else 0.0
    if takeoff > d.max_takeoff_mass_kg + 1e-12:
        field_name = "start.carried_kg" if carried > 0 else "waypoints.payload_kg"
        also = f" + {carried:g} kg carried" if carried > 0 else ""
        raise ProblemError(
            f"{field_name}: take-off mass {takeoff:.3f} kg (empty {d.empty_mass_kg:g} kg +"
            f" parcels{also}) exceeds the maximum take-off mass {d.max_takeoff_mass_kg:g} kg"
        )
    # The lightest the drone can be is with every parcel dropped and no pickup made.
    lightest = takeoff - sum(max(w.payload_kg, 0.0) for w in problem.waypoints)
    if lightest <= 0:
        raise ProblemError(f"waypoints.payload_kg: carried mass would drop to {lightest:g} kg")
    if float(d.power.max_speed_ms(takeoff)) < d.v_min_ms:
        field_name = "start.carried_kg" if carried > 0 else "waypoints.payload_kg"
        raise ProblemError(
            f"{field_name}: at take-off mass {takeoff:.3f} kg the thrust limit allows"
            f" {float(d.power.max_speed_ms(takeoff)):.2f} m/s, below v_min_ms {d.v_min_ms:g}"
        )


def _validate_start(problem: Problem) -> None:
    """The start state's own fields: finite, in range, in the problem's frame."""
    st = problem.start
    assert st is not None
    d = problem.drone
    for name in ("x_m", "y_m", "time_s", "carried_kg", "energy_wh"):
        _finite(getattr(st, name), f"start.{name}")
    for name in ("x_m", "y_m"):
        if abs(getattr(st, name)) > OFFSET_LIMIT_M:
            raise ProblemError(
                f"start.{name}: {getattr(st, name):g} m from the depot is beyond the"
                f" {OFFSET_LIMIT_M:g} m limit"
            )
    if problem.frame == "wgs84" and (st.lat is None or st.lon is None):
        raise ProblemError("start.lat: missing (the problem is in WGS84: give lat and lon)")
    if st.time_s < 0:
        raise ProblemError(f"start.time_s: must be >= 0 seconds, got {st.time_s:g}")
    if st.carried_kg < 0:
        raise ProblemError(f"start.carried_kg: must be >= 0 kg, got {st.carried_kg:g}")
    if st.energy_wh <= 0:
        raise ProblemError(f"start.energy_wh: must be > 0 Wh, got {st.energy_wh:g}")
    if st.energy_wh > d.battery_wh + 1e-9:
        raise ProblemError(
            f"start.energy_wh: {st.energy_wh:g} Wh exceeds the battery capacity {d.battery_wh:g} Wh"
        )
    if st.energy_wh <= d.reserve_wh:
        raise ProblemError(
            f"start.energy_wh: {st.energy_wh:.2f} Wh left does not exceed the reserve"
            f" ({d.reserve_wh:.2f} Wh); fly home directly"
        )


def direct_return(problem: Problem) -> tuple[float, float]:
    """The flight from the start of the plan straight to the depot, visiting nothing: the
    speed (m/s) of least energy per metre allowed at the start mass and its energy (Wh).

    The level is chosen as the solvers choose a return leg's level (least energy per metre
    among the levels the thrust limit allows, the fastest on a tie), and the energy is
    computed with the evaluator's expression, so the evaluated plan that visits nothing costs
    exactly this. Without a start state the flight is 0 m and costs 0 Wh.
    """
    d = problem.drone
    kind, params = d.power.kind, d.power.params
    mass = problem.takeoff_mass_kg
    levels = d.speed_levels_ms
    vmax = float(max_speed_at(kind, params, mass))
    top = -1
    if mass <= d.max_takeoff_mass_kg + MASS_TOL_KG:
        for k in range(levels.size):
            if float(levels[k]) <= vmax + SPEED_TOL_MS:
                top = k
    if top < 0:
        return float(levels[0]), math.inf
    best_k, best_epm = top, math.inf
    for k in range(top, -1, -1):
        v = float(levels[k])
        epm = float(power_at(kind, params, mass, v)) / v
        if epm < best_epm:
            best_epm, best_k = epm, k
    v = float(levels[best_k])
    length = float(problem.leg_distances_m[0, 0])
    pw = float(power_at(kind, params, mass, v))
    return v, pw * length / v / 3600.0


def _validate_way_home(problem: Problem) -> None:
    """With a start state: the direct flight home must fit the energy above the reserve, so
    that the plan visiting nothing is always a feasible fallback."""
    _, e_home = direct_return(problem)
    budget = problem.energy_budget_wh
    if not e_home <= budget:
        raise ProblemError(
            f"start.energy_wh: {problem.start_energy_wh:.2f} Wh left, but flying straight home"
            f" needs {e_home:.2f} Wh above the {problem.drone.reserve_wh:.2f} Wh reserve;"
            " fly home directly"
        )


def _finite(x: float, where: str) -> None:
    if not math.isfinite(x):
        raise ProblemError(f"{where}: must be a finite number, got {x!r}")
    if abs(x) > NUMBER_LIMIT:
        raise ProblemError(
            f"{where}: {x:g} is out of range (at most {NUMBER_LIMIT:g} in magnitude)"
        )


def _show(x: Any) -> str:
    """``repr(x)`` cut to a readable length for a one-line message."""
    try:
        text = repr(x)
    except (RecursionError, ValueError):  # deep nesting, integers past the digit limit
        text = f"a {type(x).__name__}"
    return text if len(text) <= 40 else f"{text[:30]}... ({len(text)} characters)"


def _key(k: str) -> str:
    """A JSON key for a message: escaped like ``repr`` (no newlines or surrogates), cut."""
    text = repr(k)[1:-1]
    return text if len(text) <= 40 else f"{text[:30]}..."


def _check_text(x: str, where: str, *, blank_ok: bool = False) -> None:
    """A name that can be printed and written: valid Unicode (no lone surrogates) and, unless
    ``blank_ok``, not empty or only whitespace."""
    if not blank_ok and not x.strip():
        raise ProblemError(f"{where}: must be a non-empty string, got {_show(x)}")
    try:
        x.encode("utf-8")
    except UnicodeEncodeError:
        raise ProblemError(
            f"{where}: {_show(x)} holds a lone surrogate, which is not a character"
        ) from None


def _check_id(x: str, where: str) -> None:
    """A waypoint id: a printable name without commas (``--order`` lists ids with commas)."""
    _check_text(x, where)
    if "," in x:
        raise ProblemError(f"{where}: {_show(x)} holds a comma, which --order uses between ids")
    if x != x.strip():
        raise ProblemError(f"{where}: {_show(x)} begins or ends with whitespace")


# ---------------------------------------------------------------------------------------
# Reading problem JSON.

_TOP = {
    "name",
    "depot",
    "waypoints",
    "drone",
    "description",
    "payload_bays",
    "timing",
    "flight",
    "start",
}
_START = {"lat", "lon", "x_m", "y_m", "time_s", "carried_kg", "energy_wh"}
_WP = {"id", "lat", "lon", "x_m", "y_m", "payload_kg", "deadline_s", "app", "service_s", "bay"}
_DRONE = {
    "profile",
    "empty_mass_kg",
    "max_takeoff_mass_kg",
    "battery_wh",
    "battery_mah",
    "nominal_voltage_v",
    "initial_charge",
    "reserve_wh",
    "reserve_fraction",
    "v_min_ms",
    "v_max_ms",
    "speed_step_ms",
    "v_min",
    "v_max",
    "speed_step",
}
_ALIASES = {"v_min": "v_min_ms", "v_max": "v_max_ms", "speed_step": "speed_step_ms"}


def _number(obj: Mapping[str, Any], key: str, where: str, default: float | None = None) -> float:
    if key not in obj:
        if default is None:
            raise ProblemError(f"{where}.{key}: missing")
        return default
    x = obj[key]
    if isinstance(x, bool) or not isinstance(x, int | float):
        raise ProblemError(f"{where}.{key}: must be a number, got {_show(x)}")
    v = as_finite(x)
    if v is None and isinstance(x, int):
        raise ProblemError(
            f"{where}.{key}: a {len(str(abs(x)))}-digit integer is out of range (at most"
            f" {NUMBER_LIMIT:g} in magnitude)"
        )
    if v is None:
        raise ProblemError(f"{where}.{key}: must be a finite number, got {_show(x)}")
    if abs(v) > NUMBER_LIMIT:
        raise ProblemError(
            f"{where}.{key}: {v:g} is out of range (at most {NUMBER_LIMIT:g} in magnitude)"
        )
    return v


def _string(obj: Mapping[str, Any], key: str, where: str) -> str:
    if key not in obj:
        raise ProblemError(f"{where}.{key}: missing")
    x = obj[key]
    if not isinstance(x, str):
        raise ProblemError(f"{where}.{key}: must be a non-empty string, got {_show(x)}")
    _check_text(x, f"{where}.{key}")
    return x


def _object(x: Any, where: str, allowed: set[str]) -> Mapping[str, Any]:
    if not isinstance(x, Mapping):
        raise ProblemError(f"{where}: must be a JSON object")
    unknown = sorted(set(x) - allowed)
    if unknown:
        raise ProblemError(f"{where}.{_key(unknown[0])}: unknown field")
    return x


def _position(obj: Mapping[str, Any], where: str) -> tuple[str, float, float]:
    has_geo = "lat" in obj or "lon" in obj
    has_local = "x_m" in obj or "y_m" in obj
    if has_geo and has_local:
        raise ProblemError(f"{where}: give lat/lon or x_m/y_m, not both")
    if has_geo:
        lat = _number(obj, "lat", where)
        lon = _number(obj, "lon", where)
        if not -90 <= lat <= 90:
            raise ProblemError(f"{where}.lat: must be within [-90, 90] degrees, got {lat:g}")
        if not -180 <= lon <= 180:
            raise ProblemError(f"{where}.lon: must be within [-180, 180] degrees, got {lon:g}")
        return "wgs84", lat, lon
    if has_local:
        x, y = _number(obj, "x_m", where), _number(obj, "y_m", where)
        for key, v in (("x_m", x), ("y_m", y)):
            if abs(v) > COORD_LIMIT_M:
                raise ProblemError(f"{where}.{key}: must be within ±{COORD_LIMIT_M:g} m, got {v:g}")
        return "local", x, y
    raise ProblemError(f"{where}: missing position (lat/lon or x_m/y_m)")


def resolve_drone(spec: Any) -> Drone:
    """A drone from a profile name or from ``{"profile": ..., overrides...}``."""
    if isinstance(spec, str):
        spec = {"profile": spec}
    obj = dict(_object(spec, "drone", _DRONE))
    for alias, canonical in _ALIASES.items():
        if alias in obj:
            if canonical in obj:
                raise ProblemError(f"drone.{alias}: give {alias} or {canonical}, not both")
            obj[canonical] = obj.pop(alias)
    name = _string(obj, "profile", "drone")
    try:
        prof = load_profile(name)
    except ProfileError as exc:
        raise ProblemError(str(exc)) from None
    if "battery_wh" in obj and "battery_mah" in obj:
        raise ProblemError("drone.battery_mah: give battery_wh or battery_mah, not both")
    if "battery_mah" in obj:
        volts_default = prof.battery_nominal_voltage_v
        if "nominal_voltage_v" not in obj and volts_default is None:
            raise ProblemError("drone.nominal_voltage_v: missing (needed with battery_mah)")
        volts = _number(obj, "nominal_voltage_v", "drone", volts_default)
        battery_wh = _number(obj, "battery_mah", "drone") * volts / 1000.0
    elif "nominal_voltage_v" in obj:
        raise ProblemError("drone.nominal_voltage_v: only meaningful with battery_mah")
    else:
        battery_wh = _number(obj, "battery_wh", "drone", prof.battery_wh)
    if "reserve_wh" in obj and "reserve_fraction" in obj:
        raise ProblemError("drone.reserve_wh: give reserve_wh or reserve_fraction, not both")
    if "reserve_wh" in obj:
        reserve_wh = _number(obj, "reserve_wh", "drone")
    else:
        frac = _number(obj, "reserve_fraction", "drone", prof.reserve_fraction)
        if not 0 <= frac < 1:
            raise ProblemError(f"drone.reserve_fraction: must be in [0, 1), got {frac:g}")
        reserve_wh = frac * battery_wh
    return Drone(
        # a shipped profile by its name, any other by the path it was loaded from, so that a
        # plan and a saved problem name the very file whose model judged them
        profile=name,
        empty_mass_kg=_number(obj, "empty_mass_kg", "drone", prof.empty_mass_kg),
        max_takeoff_mass_kg=_number(obj, "max_takeoff_mass_kg", "drone", prof.max_takeoff_mass_kg),
        battery_wh=battery_wh,
        initial_charge=_number(obj, "initial_charge", "drone", 1.0),
        reserve_wh=reserve_wh,
        v_min_ms=_number(obj, "v_min_ms", "drone", prof.v_min_ms),
        v_max_ms=_number(obj, "v_max_ms", "drone", prof.v_max_ms),
        speed_step_ms=_number(obj, "speed_step_ms", "drone", prof.speed_step_ms),
        power=prof.power,
    )


def problem_from_dict(data: Any, default_name: str = "problem") -> Problem:
    """Build and validate a :class:`Problem` from a parsed problem JSON document."""
    top = _object(data, "problem", _TOP)
    if "depot" not in top:
        raise ProblemError("depot: missing")
    if "waypoints" not in top:
        raise ProblemError("waypoints: missing")
    if "drone" not in top:
        raise ProblemError('drone: missing (a profile name such as "quad-1kg", or an object)')
    name = top.get("name", default_name)
    if not isinstance(name, str):
        raise ProblemError(f"name: must be a string, got {_show(name)}")
    _check_text(name, "name", blank_ok=True)
    depot_obj = _object(top["depot"], "depot", {"lat", "lon", "x_m", "y_m"})
    frame, a, b = _position(depot_obj, "depot")
    raw_wps = top["waypoints"]
    if not isinstance(raw_wps, list):
        raise ProblemError("waypoints: must be a list")
    if not raw_wps:
        raise ProblemError("waypoints: the list is empty; give at least one waypoint")
    if frame == "wgs84":
        depot = Depot(0.0, 0.0, lat=a, lon=b)
    else:
        depot = Depot(a, b)
    wps: list[Waypoint] = []
    for i, raw in enumerate(raw_wps):
        where = f"waypoints[{i}]"
        obj = _object(raw, where, _WP)
        wframe, p, q = _position(obj, where)
        if wframe != frame:
            raise ProblemError(
                f"{where}: position in {wframe} but the depot is in {frame}; use one frame"
            )
        wid = obj.get("id")
        if not isinstance(wid, str):
            raise ProblemError(f"{where}.id: must be a non-empty string, got {_show(wid)}")
        _check_id(wid, f"{where}.id")
        if frame == "wgs84":
            x, y = geo.to_local(p, q, a, b)
            lat, lon = p, q
        else:
            x, y, lat, lon = p - a, q - b, None, None
        wps.append(
            Waypoint(
                id=wid,
                x_m=x,
                y_m=y,
                payload_kg=_number(obj, "payload_kg", where),
                deadline_s=_number(obj, "deadline_s", where),
                app=_string(obj, "app", where),
                service_s=_number(obj, "service_s", where, 0.0),
                lat=lat,
                lon=lon,
                bay=_bay_ref(obj, where),
            )
        )
    start = _start_from_dict(top["start"], frame, a, b) if "start" in top else None
    if frame == "local":
        depot = Depot(0.0, 0.0)
    try:
        bays = bays_from_json(top["payload_bays"]) if "payload_bays" in top else ()
    except BayError as exc:
        raise ProblemError(str(exc)) from None
    timing = top.get("timing", "cruise")
    if not isinstance(timing, str):
        raise ProblemError(f"timing: must be cruise or flight, got {timing!r}")
    try:
        flight = spec_from_json(top["flight"]) if "flight" in top else None
        if flight is None and timing == "flight":
            flight = _profile_flight(top["drone"])
    except FlightError as exc:
        raise ProblemError(str(exc)) from None
    return Problem(
        name=name,
        depot=depot,
        waypoints=tuple(wps),
        drone=resolve_drone(top["drone"]),
        frame=frame,
        payload_bays=bays,
        timing=timing,
        flight=flight,
        start=start,
    )


def _start_from_dict(raw: Any, frame: str, a: float, b: float) -> Start:
    """The ``start`` object of a problem file, in the depot's frame (depot at ``a``, ``b``:
    lat/lon degrees or x_m/y_m metres)."""
    obj = _object(raw, "start", _START)
    sframe, p, q = _position(obj, "start")
    if sframe != frame:
        raise ProblemError(
            f"start: position in {sframe} but the depot is in {frame}; use one frame"
        )
    if "energy_wh" not in obj:
        raise ProblemError("start.energy_wh: missing (battery energy left at the start, Wh)")
    if frame == "wgs84":
        x, y = geo.to_local(p, q, a, b)
        lat, lon = p, q
    else:
        x, y, lat, lon = p - a, q - b, None, None
    return Start(
        x_m=x,
        y_m=y,
        energy_wh=_number(obj, "energy_wh", "start"),
        time_s=_number(obj, "time_s", "start", 0.0),
        carried_kg=_number(obj, "carried_kg", "start", 0.0),
        lat=lat,
        lon=lon,
    )


def _profile_flight(spec: Any) -> FlightSpec | None:
    """The flight model of the drone's profile (its ``flight`` section), if it has one."""
    ref = (
        spec
        if isinstance(spec, str)
        else spec.get("profile")
        if isinstance(spec, Mapping)
        else None
    )
    if not isinstance(ref, str):
        return None
    try:
        raw = load_profile(ref).raw.get("flight")
    except ProfileError:
        return None
    return spec_from_json(raw) if raw is not None else None


def _bay_ref(obj: Mapping[str, Any], where: str) -> str | None:
    if "bay" not in obj:
        return None
    x = obj["bay"]
    if not isinstance(x, str) or not x:
        raise ProblemError(f"{where}.bay: must be a bay id (a non-empty string), got {x!r}")
    return x


def load_problem(path: str | Path) -> Problem:
    """Read and validate a problem JSON file. Raises :class:`ProblemError` with one line."""
    p = Path(path)
    return problem_from_dict(read_json(p, ProblemError), default_name=p.stem)


def waypoints_from_rows(rows: Sequence[Mapping[str, Any]]) -> tuple[Waypoint, ...]:
    """Waypoints from local-frame mappings (``x_m``, ``y_m`` relative to the depot)."""
    return tuple(
        Waypoint(
            id=str(r["id"]),
            x_m=float(r["x_m"]),
            y_m=float(r["y_m"]),
            payload_kg=float(r["payload_kg"]),
            deadline_s=float(r["deadline_s"]),
            app=str(r["app"]),
            service_s=float(r.get("service_s", 0.0)),
        )
        for r in rows
    )
