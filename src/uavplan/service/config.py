"""The service's configuration file (TOML): where it listens, its journal, the drone, the
autopilot link and the applications allowed to submit requests.

Every error is a :class:`ConfigError` whose message is one line naming the key
(``service.quiet_s: must be a number > 0, got 'x'``). With no file the embedded defaults
describe the demo: loopback, a journal in the working folder, the shipped campus depot,
``quad-1kg`` and the simulated vehicle.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from uavplan.bays import BayError, PayloadBay, bays_from_json
from uavplan.errors import ProblemError, UavplanError
from uavplan.formats import FormatError
from uavplan.formats.mission import RELEASES, MissionOptions
from uavplan.numbers_in import number_at
from uavplan.problem import Drone, problem_from_dict, resolve_drone

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

DEFAULT_LISTEN = "127.0.0.1:8750"
DEFAULT_DEPOT = (52.19826, 0.12056)
"""The shipped campus example's depot (lat, lon degrees)."""
FIRMWARE_CHOICES = ("auto", "ardupilot", "px4")
APP_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


class ConfigError(UavplanError, ValueError):
    """A bad configuration: one line naming the key and the problem."""


@dataclass(frozen=True)
class AppEntry:
    """An application (or, with ``operator``, an operator) and its token's SHA-256 (hex)."""

    name: str
    token_sha256: str
    operator: bool = False


@dataclass(frozen=True)
class ServiceSection:
    """``[service]``: listening address, journal, batching and planning limits.

    quiet_s: a batch closes after this many seconds without a new request (s).
    plan_time_limit_s: the solver's time limit for one sortie (s).
    max_queued_per_app: most requests one application may have waiting (queued/planned/deferred).
    max_body_bytes: largest accepted request body (bytes); larger ones get 413.
    max_stops: most stops in one sortie (the rest wait for the next).
    method: the solver (``uavplan.solve`` method).
    energy_margin_wh: in flight, replan when the energy used exceeds the plan's by more (Wh).
    """

    host: str = "127.0.0.1"
    port: int = 8750
    journal: Path = Path("uavplan-journal.sqlite3")
    quiet_s: float = 5.0
    plan_time_limit_s: float = 1.0
    max_queued_per_app: int = 100
    max_body_bytes: int = 16384
    max_stops: int = 12
    method: str = "auto"
    seed: int = 0
    energy_margin_wh: float = 3.0


@dataclass(frozen=True)
class AutopilotSection:
    """``[autopilot]``: the MAVLink link and how a plan becomes its mission.

    connection: ``sim`` or a MAVLink address (``udpin://0.0.0.0:14550``,
        ``tcp://127.0.0.1:5760``, ``serial:///dev/ttyACM0:57600``).
    firmware: ``auto`` (from the autopilot's HEARTBEAT), ``ardupilot`` or ``px4``.
    altitude_m: cruise altitude above home (m). release: payload-release action.
    sim_speedup: how much faster than real time the simulated vehicle flies (and the service's
        clock runs with it).
    upload_timeout_s, upload_retries: per-message timeout (s) and retries of the mission upload.
    bays: the payload bays (``[[autopilot.bays]]``: ``id`` and ``servo`` + ``pwm``, or
        ``gripper``); each holds one parcel, so a sortie loads at most one delivery per bay
        and each loaded parcel is released from its own bay. Default: eight servo bays on
        outputs 9-16 opened at 1900 us. With an empty list the ``release`` action releases
        everything at once, so a sortie then loads at most one delivery.
    """

    connection: str = "sim"
    firmware: str = "auto"
    altitude_m: float = 30.0
    release: str = "gripper"
    min_hold_s: float = 2.0
    sim_speedup: float = 20.0
    upload_timeout_s: float = 1.0
    upload_retries: int = 3
    bays: tuple[PayloadBay, ...] = field(default_factory=lambda: DEFAULT_BAYS)

    def mission_options(self, firmware: str) -> MissionOptions:
        """Mission options for the resolved firmware (``ardupilot`` or ``px4``)."""
        return MissionOptions(
            altitude_m=self.altitude_m,
            min_hold_s=self.min_hold_s,
            release=self.release,
            firmware=firmware,
        )


@dataclass(frozen=True)
class Config:
    """The whole configuration. ``path`` is the file it came from (None: embedded defaults)."""

    service: ServiceSection
    depot: tuple[float, float]
    drone_spec: Any
    drone: Drone = field(repr=False)
    autopilot: AutopilotSection
    apps: tuple[AppEntry, ...]
    path: Path | None = None

    def with_apps(self, apps: tuple[AppEntry, ...]) -> Config:
        """A copy with another list of applications."""
        return replace(self, apps=apps)


def _where(section: str, key: str) -> str:
    return f"{section}.{key}" if section else key


def _num(
    obj: Mapping[str, Any], section: str, key: str, default: float, *, positive: bool = True
) -> float:
    where = _where(section, key)
    x = number_at(obj, key, section, ConfigError, default)
    if positive and x <= 0:
        raise ConfigError(f"{where}: must be > 0, got {obj[key]!r}")
    return x


def _int(obj: Mapping[str, Any], section: str, key: str, default: int, least: int = 1) -> int:
    if key not in obj:
        return default
    x = obj[key]
    if isinstance(x, bool) or not isinstance(x, int) or x < least:
        raise ConfigError(f"{_where(section, key)}: must be an integer >= {least}, got {x!r}")
    return x


def _str(obj: Mapping[str, Any], section: str, key: str, default: str | None) -> str:
    if key not in obj:
        if default is None:
            raise ConfigError(f"{_where(section, key)}: missing")
        return default
    x = obj[key]
    if not isinstance(x, str) or not x:
        raise ConfigError(f"{_where(section, key)}: must be a non-empty string, got {x!r}")
    return x


def _table(doc: Mapping[str, Any], key: str, allowed: set[str]) -> Mapping[str, Any]:
    x = doc.get(key, {})
    if not isinstance(x, Mapping):
        raise ConfigError(f"{key}: must be a table ([{key}])")
    unknown = sorted(set(x) - allowed)
    if unknown:
        raise ConfigError(f"{key}.{unknown[0]}: unknown key")
    return x


def parse_listen(text: str, where: str = "service.listen") -> tuple[str, int]:
    """``"HOST:PORT"`` -> (host, port). Port 0 asks the system for a free port."""
    host, sep, port_text = text.rpartition(":")
    if not sep or not host:
        raise ConfigError(f"{where}: expected HOST:PORT, got {text!r}")
    try:
        port = int(port_text)
    except ValueError:
        raise ConfigError(f"{where}: port must be an integer, got {port_text!r}") from None
    if not 0 <= port <= 65535:
        raise ConfigError(f"{where}: port must be in [0, 65535], got {port}")
    return host.strip("[]"), port


_SERVICE_KEYS = {
    "listen",
    "journal",
    "quiet_s",
    "plan_time_limit_s",
    "max_queued_per_app",
    "max_body_bytes",
    "max_stops",
    "method",
    "seed",
    "energy_margin_wh",
}
_DRONE_KEYS = {"depot", "drone"}
_AUTOPILOT_KEYS = {
    "connection",
    "firmware",
    "altitude_m",
    "release",
    "min_hold_s",
    "sim_speedup",
    "upload_timeout_s",
    "upload_retries",
    "bays",
}
_APP_KEYS = {"name", "token_sha256", "operator"}
_CONNECTION = re.compile(r"^(sim|udpin://.+:\d+|udpout://.+:\d+|tcp://.+:\d+|serial://.+)$")


DEFAULT_BAYS: tuple[PayloadBay, ...] = tuple(
    PayloadBay(id=f"bay{k + 1}", kind="servo", channel=9 + k, pwm=1900) for k in range(8)
)
"""The embedded default: eight servo bays on outputs 9-16, opened at 1900 us."""


def _bays(a: Mapping[str, Any]) -> tuple[PayloadBay, ...]:
    """``[[autopilot.bays]]``, validated as a problem's ``payload_bays``."""
    if "bays" not in a:
        return DEFAULT_BAYS
    raw = a["bays"]
    if isinstance(raw, list) and not raw:
        return ()
    try:
        return bays_from_json(raw)
    except BayError as exc:
        msg = f"autopilot.{exc}".replace("autopilot.payload_bays", "autopilot.bays")
        raise ConfigError(msg) from None


def config_from_dict(doc: Mapping[str, Any], path: Path | None = None) -> Config:
    """Validate a parsed TOML document. Relative journal paths are relative to the file."""
    from uavplan.solvers import METHODS

    unknown = sorted(set(doc) - {"service", "drone", "autopilot", "apps"})
    if unknown:
        raise ConfigError(f"{unknown[0]}: unknown section")
    s = _table(doc, "service", _SERVICE_KEYS)
    host, port = parse_listen(_str(s, "service", "listen", DEFAULT_LISTEN))
    journal = Path(_str(s, "service", "journal", "uavplan-journal.sqlite3"))
    if path is not None and not journal.is_absolute():
        journal = path.parent / journal
    method = _str(s, "service", "method", "auto")
    if method not in METHODS:
        raise ConfigError(f"service.method: unknown {method!r} (known: {', '.join(METHODS)})")
    service = ServiceSection(
        host=host,
        port=port,
        journal=journal,
        quiet_s=_num(s, "service", "quiet_s", 5.0),
        plan_time_limit_s=_num(s, "service", "plan_time_limit_s", 1.0),
        max_queued_per_app=_int(s, "service", "max_queued_per_app", 100),
        max_body_bytes=_int(s, "service", "max_body_bytes", 16384, least=256),
        max_stops=_int(s, "service", "max_stops", 12),
        method=method,
        seed=_int(s, "service", "seed", 0, least=0),
        energy_margin_wh=_num(s, "service", "energy_margin_wh", 3.0),
    )

    d = _table(doc, "drone", _DRONE_KEYS)
    depot = DEFAULT_DEPOT
    if "depot" in d:
        dep = d["depot"]
        if not isinstance(dep, Mapping) or set(dep) != {"lat", "lon"}:
            raise ConfigError("drone.depot: must be a table with lat and lon (degrees)")
        lat = _num(dep, "drone.depot", "lat", 0.0, positive=False)
        lon = _num(dep, "drone.depot", "lon", 0.0, positive=False)
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            raise ConfigError(f"drone.depot: not a latitude, longitude in degrees: {lat}, {lon}")
        depot = (lat, lon)
    drone_spec: Any = d.get("drone", "quad-1kg")
    if isinstance(drone_spec, Mapping):
        drone_spec = dict(drone_spec)
    try:
        drone = resolve_drone(drone_spec)
        # the drone's own checks (battery, reserve, speeds) live in the problem's validation
        problem_from_dict(
            {
                "depot": {"lat": depot[0], "lon": depot[1]},
                "waypoints": [
                    {
                        "id": "check",
                        "lat": depot[0],
                        "lon": depot[1],
                        "payload_kg": 0.0,
                        "deadline_s": 0.0,
                        "app": "check",
                    }
                ],
                "drone": drone_spec,
            }
        )
    except ProblemError as exc:
        raise ConfigError(f"drone.{exc}") from None

    a = _table(doc, "autopilot", _AUTOPILOT_KEYS)
    connection = _str(a, "autopilot", "connection", "sim")
    if not _CONNECTION.match(connection):
        raise ConfigError(
            "autopilot.connection: expected sim, udpin://HOST:PORT, udpout://HOST:PORT,"
            f" tcp://HOST:PORT or serial://DEVICE:BAUD, got {connection!r}"
        )
    firmware = _str(a, "autopilot", "firmware", "auto")
    if firmware not in FIRMWARE_CHOICES:
        raise ConfigError(
            f"autopilot.firmware: unknown {firmware!r} (known: {', '.join(FIRMWARE_CHOICES)})"
        )
    release = _str(a, "autopilot", "release", "gripper")
    if release not in RELEASES:
        raise ConfigError(f"autopilot.release: unknown {release!r} (known: {', '.join(RELEASES)})")
    autopilot = AutopilotSection(
        connection=connection,
        firmware=firmware,
        altitude_m=_num(a, "autopilot", "altitude_m", 30.0),
        release=release,
        min_hold_s=_num(a, "autopilot", "min_hold_s", 2.0, positive=False),
        sim_speedup=_num(a, "autopilot", "sim_speedup", 20.0),
        upload_timeout_s=_num(a, "autopilot", "upload_timeout_s", 1.0),
        upload_retries=_int(a, "autopilot", "upload_retries", 3, least=0),
        bays=_bays(a),
    )
    try:
        autopilot.mission_options("px4")
    except FormatError as exc:
        msg = str(exc).replace("--altitude", "autopilot.altitude_m")
        raise ConfigError(msg.replace("--min-hold", "autopilot.min_hold_s")) from None

    raw_apps = doc.get("apps", [])
    if not isinstance(raw_apps, list):
        raise ConfigError("apps: must be an array of tables ([[apps]])")
    apps: list[AppEntry] = []
    names: set[str] = set()
    for i, raw in enumerate(raw_apps):
        where = f"apps[{i}]"
        if not isinstance(raw, Mapping):
            raise ConfigError(f"{where}: must be a table")
        unknown = sorted(set(raw) - _APP_KEYS)
        if unknown:
            raise ConfigError(f"{where}.{unknown[0]}: unknown key")
        name = _str(raw, where, "name", None)
        if not APP_NAME.match(name):
            raise ConfigError(f"{where}.name: letters, digits, '_', '.', '-' only, got {name!r}")
        if name in names:
            raise ConfigError(f"{where}.name: duplicate application {name!r}")
        names.add(name)
        digest = _str(raw, where, "token_sha256", None)
        if not re.fullmatch(r"[0-9a-f]{64}", digest):
            raise ConfigError(f"{where}.token_sha256: must be 64 lowercase hex digits")
        operator = raw.get("operator", False)
        if not isinstance(operator, bool):
            raise ConfigError(f"{where}.operator: must be true or false, got {operator!r}")
        apps.append(AppEntry(name, digest, operator))
    return Config(
        service=service,
        depot=depot,
        drone_spec=drone_spec,
        drone=drone,
        autopilot=autopilot,
        apps=tuple(apps),
        path=path,
    )


def parse_toml(text: str) -> dict[str, Any]:
    """Parse TOML text (raises ``tomllib.TOMLDecodeError``)."""
    return tomllib.loads(text)


def load_config(path: Path | None) -> Config:
    """Read and validate a config file; ``None`` gives the embedded demo defaults."""
    if path is None:
        return config_from_dict({})
    if not path.is_file():
        raise ConfigError(f"{path}: no such config file")
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot be read ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    return config_from_dict(doc, path)


def app_block(entry: AppEntry) -> str:
    """The ``[[apps]]`` TOML block of one application."""
    lines = ["", "[[apps]]", f'name = "{entry.name}"', f'token_sha256 = "{entry.token_sha256}"']
    if entry.operator:
        lines.append("operator = true")
    return "\n".join(lines) + "\n"


STARTER_CONFIG = """\
# uavplan serve configuration (see docs/service.md)
[service]
listen = "127.0.0.1:8750"
journal = "uavplan-journal.sqlite3"
quiet_s = 5
plan_time_limit_s = 1.0

[drone]
depot = { lat = 52.19826, lon = 0.12056 }
drone = "quad-1kg"

[autopilot]
connection = "sim"
firmware = "auto"
altitude_m = 30
release = "gripper"
sim_speedup = 20
"""
