"""Fitting the flight model's free quantities to flown traces, and reading the result.

The firmware parameters (accelerations, jerks, speeds, radii) are read, not fitted: each
trace comes with the parameter values its autopilot flew with. What no parameter states,
:data:`uavplan.flight.params.FITTED` (the delay before a leg starts to move, the settling at
a stop, the take-off and landing overheads, the cruise speed ratio, the corner speed and
jerk), is fitted by least squares on the *durations* the traces show: the take-off, every
leg (previous departure to arrival), every stop (arrival to departure), the return (last
departure to home) and the landing (home to disarm). Each quantity is searched in turn by
golden section inside physical bounds, for a few sweeps (coordinate descent); the corner
jerk only when a trace flies through a corner. The corner constant is not fitted on
durations but measured: the slowest speed through each corner the geometry limits gives
``C = v^2 (1 / sin(phi) - 1)`` (:func:`corner_constant`).

A trace ``DIR/NAME.csv`` (or ``.bin``, ``.ulg``) takes its mission from ``DIR/NAME.waypoints``
or ``DIR/NAME.mavlink.json`` and its parameters from ``DIR/NAME.json`` (``{"params": {...}}``,
as the SITL summaries), ``DIR/NAME.parm`` / ``.param`` (``NAME VALUE`` lines), or from the
log itself (DataFlash ``PARM`` messages, ULog initial parameters).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uavplan.flight import ardupilot, px4
from uavplan.flight.errors import FlightError
from uavplan.flight.missions import Mission, Step, nav_steps, read_mission
from uavplan.flight.params import FITTED, FlightParams, FlightParamsError
from uavplan.flight.predict import Row, compare, predict, summary
from uavplan.flight.traces import Events, corner_passes, flown_events, read_trace

BOUNDS: dict[str, tuple[float, float]] = {
    "start_delay_s": (0.0, 5.0),
    "settle_s": (0.0, 5.0),
    "takeoff_extra_s": (-5.0, 20.0),
    "landing_extra_s": (0.0, 30.0),
    "speed_ratio": (0.9, 1.1),
    "corner_accel_m2s2": (0.3, 30.0),
    "corner_jerk_ms3": (0.2, 20.0),
    "speed_carry_s": (0.0, 30.0),
}
"""Search interval of each fitted quantity (units as in ``FLIGHT_PARAMS``)."""
SWEEPS = 4
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
_STEPS = 40


class FitError(FlightError):
    """Traces that cannot be fitted; the message names the file and the problem."""


@dataclass(frozen=True)
class Flight:
    """One flown mission: its steps, the flown events, and its firmware's parameters."""

    name: str
    firmware: str
    firmware_params: Mapping[str, float]
    mission: Mission
    steps: tuple[Step, ...]
    flown: Events
    corners: tuple[tuple[float, float, float, float], ...] = ()
    """Corners flown through: (turn angle rad, slowest speed m/s, speeds in and out m/s)."""


def trace_stem(trace: Path) -> str:
    """The trace's name without ``.csv``, ``.csv.gz``, ``.bin`` or ``.ulg``."""
    name = trace.name
    for suf in (".csv.gz", ".csv", ".bin", ".ulg"):
        if name.lower().endswith(suf):
            return name[: -len(suf)]
    return trace.stem


def _sidecar(trace: Path, suffixes: Sequence[str]) -> Path | None:
    stem = trace_stem(trace)
    for suf in suffixes:
        p = trace.with_name(stem + suf)
        if p.is_file():
            return p
    return None


def _param_file(path: Path) -> dict[str, float]:
    if path.suffix == ".json":
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise FitError(f"{path.name}: not valid JSON ({exc.msg})") from None
        params = data.get("params", data) if isinstance(data, dict) else None
        if not isinstance(params, dict):
            raise FitError(f"{path.name}: expected an object with 'params'")
        return {str(k): float(v) for k, v in params.items() if isinstance(v, int | float)}
    out: dict[str, float] = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        parts = line.replace(",", " ").split()
        if len(parts) >= 2 and not parts[0].startswith("#"):
            try:
                out[parts[0]] = float(parts[1])
            except ValueError:
                continue
    return out


def _log_params(trace: Path) -> dict[str, float]:
    try:
        if trace.suffix.lower() == ".bin":
            from pymavlink import DFReader

            log: Any = DFReader.DFReader_binary(str(trace))
            out: dict[str, float] = {}
            while (m := log.recv_match(type="PARM")) is not None:
                out[str(m.Name)] = float(m.Value)
            return out
        if trace.suffix.lower() == ".ulg":
            from pyulog import ULog

            u: Any = ULog(str(trace), [])
            return {str(k): float(v) for k, v in u.initial_parameters.items()}
    except ImportError:
        return {}
    return {}


def firmware_of(mission: Mission, params: Mapping[str, float]) -> str:
    """``ardupilot`` or ``px4``: from the parameter names, else from the mission layout
    (a home item at seq 0 is ArduPilot's convention)."""
    if any(k.startswith("WPNAV_") for k in params):
        return "ardupilot"
    if any(k.startswith("MPC_") for k in params):
        return "px4"
    return "ardupilot" if mission.has_home_item else "px4"


def model_for(
    firmware: str,
    firmware_params: Mapping[str, float],
    fitted: Mapping[str, float],
    altitude_m: float = 30.0,
) -> FlightParams:
    """The flight model of ``firmware`` with the given parameters and fitted quantities."""
    if firmware == "ardupilot":
        return ardupilot.flight_params(firmware_params, fitted, altitude_m=altitude_m)
    return px4.flight_params(firmware_params, fitted, altitude_m=altitude_m)


def load_flight(
    trace: str | Path,
    mission: str | Path | None = None,
    params: str | Path | None = None,
    firmware: str | None = None,
) -> Flight:
    """A flown mission from a trace and its mission and parameter files (see the module)."""
    t = Path(trace)
    tr = read_trace(t)
    mpath = Path(mission) if mission else _sidecar(t, (".waypoints", ".mavlink.json", ".txt"))
    if mpath is None:
        raise FitError(f"{t.name}: no mission beside it (NAME.waypoints or NAME.mavlink.json)")
    m = read_mission(mpath)
    ppath = Path(params) if params else _sidecar(t, (".json", ".parm", ".param", ".params"))
    values = _param_file(ppath) if ppath is not None else _log_params(t)
    fw = firmware or firmware_of(m, values)
    steps = nav_steps(m)
    radius = model_for(fw, values, {}).values["radius_m"]
    flown = flown_events(tr, m, steps, radius)
    if not math.isfinite(flown.takeoff_s):
        raise FitError(f"{t.name}: the trace never moves past the take-off item")
    corners = tuple(corner_passes(tr, m, steps, flown))
    return Flight(trace_stem(t), fw, values, m, tuple(steps), flown, corners)


def residuals(pred: Events, flown: Events) -> list[float]:
    """Predicted minus flown durations (s): take-off, each leg and stop, return, landing."""
    out = [pred.takeoff_s - flown.takeoff_s]
    pd_prev, fd_prev = pred.takeoff_s, flown.takeoff_s
    for ps, fs in zip(pred.steps, flown.steps, strict=False):
        vals = (ps.arrive_s, ps.depart_s, fs.arrive_s, fs.depart_s)
        if not all(math.isfinite(v) for v in vals):
            break
        out.append((ps.arrive_s - pd_prev) - (fs.arrive_s - fd_prev))
        out.append((ps.depart_s - ps.arrive_s) - (fs.depart_s - fs.arrive_s))
        pd_prev, fd_prev = ps.depart_s, fs.depart_s
    if math.isfinite(flown.home_s) and math.isfinite(pred.home_s):
        out.append((pred.home_s - pd_prev) - (flown.home_s - fd_prev))
        out.append((pred.landed_s - pred.home_s) - (flown.landed_s - flown.home_s))
    return out


def _has_carried_speed(f: Flight) -> bool:
    """Whether a speed changes between two waypoints (a leg planned at the old speed)."""
    prev = None
    for a, b in zip(f.steps, f.steps[1:], strict=False):
        if a.kind == "waypoint" and b.kind == "waypoint" and prev is not None:
            if b.speed_ms != a.speed_ms:
                return True
        if a.kind == "waypoint":
            prev = a
    return False


def _has_corner(f: Flight) -> bool:
    return any(not s.stop for s in f.flown.steps)


def corner_constant(flights: Sequence[Flight]) -> float | None:
    """The corner constant ``C = v^2 (1 / sin(phi) - 1)`` (m^2/s^2): the median over the
    corners whose slowest speed stays under 90 % of both commanded speeds (the geometry,
    not the speed command, limited them); None without such corners."""
    vals = []
    for f in flights:
        for theta, vmin, vin, vout in f.corners:
            phi = 0.5 * (math.pi - theta)
            cut = 1.0 / max(math.sin(phi), 1e-9) - 1.0
            lim = min(x for x in (vin, vout) if x > 0) if (vin > 0 or vout > 0) else math.inf
            if cut > 1e-6 and vmin < 0.9 * lim:
                vals.append(vmin * vmin * cut)
    if not vals:
        return None
    vals.sort()
    mid = len(vals) // 2
    return vals[mid] if len(vals) % 2 else 0.5 * (vals[mid - 1] + vals[mid])


def _golden(fun: Callable[[float], float], lo: float, hi: float) -> float:
    a, b = lo, hi
    c = b - _GOLDEN * (b - a)
    d = a + _GOLDEN * (b - a)
    fc, fd = fun(c), fun(d)
    for _ in range(_STEPS):
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - _GOLDEN * (b - a)
            fc = fun(c)
        else:
            a, c, fc = c, d, fd
            d = a + _GOLDEN * (b - a)
            fd = fun(d)
    return 0.5 * (a + b)


@dataclass(frozen=True)
class FitResult:
    """Fitted quantities for one firmware, with the per-flight accuracy they give."""

    firmware: str
    fitted: dict[str, float]
    firmware_params: dict[str, float]
    flights: tuple[str, ...]
    rms_s: float
    per_flight: dict[str, dict[str, float]]

    def to_dict(self) -> dict[str, Any]:
        """The JSON ``uavplan flight fit`` writes (read back by :func:`load_params`)."""
        return {
            "firmware": self.firmware,
            "firmware_params": self.firmware_params,
            "fitted": {k: round(v, 4) for k, v in self.fitted.items()},
            "fit": {
                "method": "least squares on take-off, leg, stop, return and landing durations;"
                " coordinate descent by golden section within bounds",
                "bounds": {k: list(BOUNDS[k]) for k in self.fitted},
                "flights": list(self.flights),
                "rms_duration_error_s": round(self.rms_s, 4),
                "per_flight": self.per_flight,
            },
        }


def fit(flights: Sequence[Flight], start: Mapping[str, float] | None = None) -> FitResult:
    """Fit :data:`~uavplan.flight.params.FITTED` to ``flights`` (all of one firmware)."""
    if not flights:
        raise FitError("flight fit: no traces")
    fws = {f.firmware for f in flights}
    if len(fws) != 1:
        raise FitError(f"flight fit: traces of several firmwares ({', '.join(sorted(fws))})")
    fw = fws.pop()
    mod = ardupilot if fw == "ardupilot" else px4
    current = dict(mod.FITTED_DEFAULTS)
    current.update(start or {})
    names = [k for k in FITTED if k in BOUNDS and k != "corner_accel_m2s2"]
    corner_c = corner_constant(flights)
    if corner_c is not None:
        current["corner_accel_m2s2"] = corner_c
    if not any(_has_corner(f) for f in flights):
        names = [k for k in names if not k.startswith("corner_")]
    if fw != "ardupilot" or not any(_has_carried_speed(f) for f in flights):
        names = [k for k in names if k != "speed_carry_s"]

    def cost(values: Mapping[str, float]) -> float:
        total = 0.0
        for f in flights:
            fp = model_for(fw, f.firmware_params, values)
            total += sum(r * r for r in residuals(predict(f.steps, fp), f.flown))
        return total

    for _ in range(SWEEPS):
        for k in names:
            lo, hi = BOUNDS[k]

            def one(x: float, k: str = k) -> float:
                trial = dict(current)
                trial[k] = x
                return cost(trial)

            best = _golden(one, lo, hi)
            if one(best) <= cost(current):
                current[k] = best
    n = sum(
        len(residuals(predict(f.steps, model_for(fw, f.firmware_params, current)), f.flown))
        for f in flights
    )
    per = {}
    for f in flights:
        rows = accuracy(f, current)
        per[f.name] = {k: round(v, 3) for k, v in summary(rows).items()}
    kept = [*names, "corner_accel_m2s2"] if corner_c is not None else names
    return FitResult(
        fw,
        {k: current[k] for k in kept},
        {k: float(v) for k, v in flights[0].firmware_params.items()},
        tuple(f.name for f in flights),
        math.sqrt(cost(current) / max(n, 1)),
        per,
    )


def accuracy(flight: Flight, fitted: Mapping[str, float]) -> list[Row]:
    """Predicted against flown event times of ``flight`` with its own firmware parameters."""
    fp = model_for(flight.firmware, flight.firmware_params, fitted)
    return compare(predict(flight.steps, fp), flight.flown)


def load_params(path: str | Path) -> FlightParams:
    """Flight parameters from a ``uavplan flight fit`` JSON file."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise FlightParamsError(f"{p}: cannot read flight parameters ({exc})") from None
    return params_from_dict(data, str(p))


def params_from_dict(data: Any, where: str = "flight") -> FlightParams:
    """Flight parameters from the JSON form of :meth:`FitResult.to_dict`."""
    if not isinstance(data, dict) or data.get("firmware") not in ("ardupilot", "px4"):
        raise FlightParamsError(f"{where}: needs 'firmware' (ardupilot or px4)")
    fw_params = data.get("firmware_params", {})
    fitted = data.get("fitted", {})
    if not isinstance(fw_params, dict) or not isinstance(fitted, dict):
        raise FlightParamsError(f"{where}: 'firmware_params' and 'fitted' must be objects")
    return model_for(str(data["firmware"]), fw_params, fitted)
