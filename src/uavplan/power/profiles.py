"""Drone profiles: vehicle data (masses, battery, speed range) plus a power model, as JSON.

A profile is a JSON file. Every number may be given plainly or as
``{"value": ..., "unit": ..., "source": ...}`` so that each parameter carries its unit and
where it comes from. Shipped profiles live in ``uavplan/power/profiles/`` and load by name;
any other profile loads from a path. A profile may carry the vehicle's flight model
(``flight``: ``{"firmware": ..., "params": ..., "fitted": ...}``, :mod:`uavplan.flight.spec`),
which flight-timed problems without their own ``flight`` use.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from uavplan.errors import ProfileError  # also importable from here, its former home
from uavplan.jsonio import parse_json
from uavplan.power._params import param_value
from uavplan.power.models import KernelPowerModel, from_spec


@dataclass(frozen=True)
class DroneProfile:
    """A vehicle as shipped: masses (kg), battery (Wh), speed range (m/s), power model."""

    name: str
    description: str
    empty_mass_kg: float
    max_takeoff_mass_kg: float
    battery_wh: float
    reserve_fraction: float
    v_min_ms: float
    v_max_ms: float
    speed_step_ms: float
    power: KernelPowerModel
    battery_nominal_voltage_v: float | None = None
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)


def shipped_profiles() -> list[str]:
    """Names of the profiles shipped with the package, sorted."""
    folder = resources.files("uavplan.power") / "profiles"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".json"))


def _read(name_or_path: str) -> tuple[dict[str, Any], str]:
    folder = resources.files("uavplan.power") / "profiles"
    known = ", ".join(shipped_profiles())
    unknown = f"drone.profile: unknown profile {name_or_path!r} (shipped: {known})"
    try:
        candidate = folder / f"{name_or_path}.json"
        if "/" not in name_or_path and candidate.is_file():
            text = candidate.read_text(encoding="utf-8")
            where = f"profile {name_or_path!r}"
        else:
            path = Path(name_or_path)
            if not (name_or_path.endswith(".json") and path.is_file()):
                raise ProfileError(unknown)
            text = path.read_text(encoding="utf-8")
            where = str(path)
    except UnicodeDecodeError as exc:
        raise ProfileError(f"drone.profile: {name_or_path!r} cannot be read ({exc})") from None
    except OSError as exc:  # e.g. a name too long for a file
        raise ProfileError(f"{unknown[:-1]}; {exc.strerror})") from None
    data = parse_json(text, where, ProfileError)
    if not isinstance(data, dict):
        raise ProfileError(f"{where}: must be a JSON object")
    return data, where


_FIELDS = {
    "name",
    "description",
    "empty_mass_kg",
    "max_takeoff_mass_kg",
    "battery_capacity_mah",
    "battery_nominal_voltage_v",
    "battery_wh",
    "reserve_fraction",
    "v_min_ms",
    "v_max_ms",
    "speed_step_ms",
    "power_model",
    "sources",
    "calibration",
    "flight",
}


def load_profile(name_or_path: str) -> DroneProfile:
    """Load a shipped profile by name (e.g. ``"quad-1kg"``) or a profile JSON by path."""
    data, where = _read(name_or_path)
    unknown = sorted(set(data) - _FIELDS)
    if unknown:
        raise ProfileError(f"{where}: unknown field {unknown[0]!r}")

    def num(key: str, default: float | None = None) -> float:
        if key not in data:
            if default is None:
                raise ProfileError(f"{where}: missing field {key!r}")
            return default
        try:
            return param_value(data[key], key)
        except ValueError as exc:
            raise ProfileError(f"{where}: {exc}") from None

    voltage: float | None = None
    if "battery_wh" in data:
        battery_wh = num("battery_wh")
    else:
        voltage = num("battery_nominal_voltage_v")
        battery_wh = num("battery_capacity_mah") * voltage / 1000.0
    try:
        power = from_spec(data.get("power_model") or {}, name=str(data.get("name", name_or_path)))
    except ValueError as exc:
        raise ProfileError(f"{where}: {exc}") from None
    name = data.get("name", name_or_path)
    description = data.get("description", "")
    for key, text in (("name", name), ("description", description)):
        if not isinstance(text, str) or not _printable(text):
            raise ProfileError(f"{where}: {key} must be a string of valid Unicode")
    empty_mass_kg = num("empty_mass_kg")
    prof = DroneProfile(
        name=name,
        description=description,
        empty_mass_kg=empty_mass_kg,
        max_takeoff_mass_kg=num("max_takeoff_mass_kg"),
        battery_wh=battery_wh,
        reserve_fraction=num("reserve_fraction", 0.2),
        v_min_ms=num("v_min_ms"),
        v_max_ms=num("v_max_ms"),
        speed_step_ms=num("speed_step_ms", 0.5),
        power=power.with_empty_mass(empty_mass_kg),
        battery_nominal_voltage_v=voltage,
        raw=data,
    )
    _check_vehicle(prof, where)
    return prof


MAX_MASS_KG = 1e4
"""Heaviest vehicle (kg) a profile may describe."""
MAX_SPEED_MS = 1e3
"""Fastest cruise speed (m/s) a profile may allow."""
MIN_SPEED_MS = 0.01
"""Slowest cruise speed (m/s) a profile or problem may allow (speed levels are rounded to
1e-9 m/s, and no delivery is flown slower)."""
MAX_BATTERY_WH = 1e7
"""Largest battery (Wh) a profile may have."""


def _printable(text: str) -> bool:
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def _check_vehicle(prof: DroneProfile, where: str) -> None:
    """Raise :class:`ProfileError` for vehicle data no drone can have (one line)."""
    checks = (
        ("empty_mass_kg", 0 < prof.empty_mass_kg <= MAX_MASS_KG, f"in (0, {MAX_MASS_KG:g}] kg"),
        (
            "max_takeoff_mass_kg",
            prof.empty_mass_kg <= prof.max_takeoff_mass_kg <= MAX_MASS_KG,
            f"in [empty_mass_kg, {MAX_MASS_KG:g}] kg",
        ),
        ("battery_wh", 0 < prof.battery_wh <= MAX_BATTERY_WH, f"in (0, {MAX_BATTERY_WH:g}] Wh"),
        ("reserve_fraction", 0 <= prof.reserve_fraction < 1, "in [0, 1)"),
        (
            "v_min_ms",
            MIN_SPEED_MS <= prof.v_min_ms <= MAX_SPEED_MS,
            f"in [{MIN_SPEED_MS:g}, {MAX_SPEED_MS:g}] m/s",
        ),
        (
            "v_max_ms",
            prof.v_min_ms <= prof.v_max_ms <= MAX_SPEED_MS,
            f"in [v_min_ms, {MAX_SPEED_MS:g}] m/s",
        ),
        ("speed_step_ms", prof.speed_step_ms > 0, "> 0 m/s"),
    )
    for key, ok, wanted in checks:
        if not ok:
            raise ProfileError(f"{where}: {key} must be {wanted}, got {getattr(prof, key):g}")


def profile_sources(profile: DroneProfile) -> dict[str, str]:
    """Each parameter's source as written in the profile (dotted names), for reports."""
    out: dict[str, str] = {}

    def walk(prefix: str, node: Any) -> None:
        if isinstance(node, Mapping):
            if "source" in node and "value" in node:
                out[prefix] = str(node["source"])
                return
            for k, v in node.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)

    walk("", profile.raw)
    return out
