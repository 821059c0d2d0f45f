"""Reading problem JSON: the one reader of problem files, one line per bad field.

The fields each object may hold are those of the model's dataclasses (:mod:`model`), plus the
few JSON-only spellings in :data:`JSON_ONLY` (a battery in mAh, a reserve as a fraction, the
short speed names).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from uavplan import geo
from uavplan.bays import BayError, bays_from_json
from uavplan.errors import ProblemError, ProfileError
from uavplan.flight.errors import FlightError
from uavplan.flight.spec import FlightSpec, spec_from_json
from uavplan.jsonio import read_json
from uavplan.numbers_in import number_at
from uavplan.numbers_in import show as _show
from uavplan.power.profiles import load_profile
from uavplan.problem.checks import check_id, check_text
from uavplan.problem.limits import COORD_LIMIT_M, NUMBER_LIMIT
from uavplan.problem.model import Depot, Drone, Problem, Start, Waypoint


def _names(cls: type) -> set[str]:
    """The JSON fields of a model dataclass: its fields that ``__init__`` takes."""
    return {f.name for f in dataclasses.fields(cls) if f.init}


ALIASES = {"v_min": "v_min_ms", "v_max": "v_max_ms", "speed_step": "speed_step_ms"}
"""Short JSON spellings of drone fields, and the field each stands for."""
JSON_ONLY: dict[str, set[str]] = {
    "problem": {"description"},
    "drone": {"battery_mah", "nominal_voltage_v", "reserve_fraction", *ALIASES},
}
"""Fields a problem file may give that no dataclass field holds: a free-text description;
a battery in mAh at a nominal voltage and a reserve as a fraction of it (turned into Wh)."""
NOT_IN_JSON: dict[str, set[str]] = {"problem": {"frame"}, "drone": {"power"}}
"""Dataclass fields a problem file does not give (the frame follows from the positions; the
power model from the profile)."""

_TOP = _names(Problem) - NOT_IN_JSON["problem"] | JSON_ONLY["problem"]
_DEPOT = _names(Depot)
_START = _names(Start)
_WP = _names(Waypoint)
_DRONE = _names(Drone) - NOT_IN_JSON["drone"] | JSON_ONLY["drone"]


def _number(obj: Mapping[str, Any], key: str, where: str, default: float | None = None) -> float:
    return number_at(obj, key, where, ProblemError, default, limit=NUMBER_LIMIT)


def _key(k: str) -> str:
    """A JSON key for a message: escaped like ``repr`` (no newlines or surrogates), cut."""
    text = repr(k)[1:-1]
    return text if len(text) <= 40 else f"{text[:30]}..."


def _string(obj: Mapping[str, Any], key: str, where: str) -> str:
    if key not in obj:
        raise ProblemError(f"{where}.{key}: missing")
    x = obj[key]
    if not isinstance(x, str):
        raise ProblemError(f"{where}.{key}: must be a non-empty string, got {_show(x)}")
    check_text(x, f"{where}.{key}")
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
    for alias, canonical in ALIASES.items():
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
    check_text(name, "name", blank_ok=True)
    depot_obj = _object(top["depot"], "depot", _DEPOT)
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
        check_id(wid, f"{where}.id")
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
