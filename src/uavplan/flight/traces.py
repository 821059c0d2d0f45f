"""Flight traces: position, altitude and current mission item over time, and the events the
flight model predicts (take-off done, arrival at and departure from each stop, home, landing).

Readers:

- **CSV** (plain or gzip-compressed, ``.csv.gz``) in the layout of the SITL traces:
  columns ``t_s`` (s since lift-off), ``lat``, ``lon`` (degrees), ``rel_alt_m`` (m above
  home), ``mission_seq`` (the current mission item, MAVLink ``MISSION_CURRENT``); other
  columns are ignored. The trace ends at disarm.
- **ArduPilot DataFlash** ``.bin`` (pymavlink's ``DFReader``): ``POS`` (``Lat``, ``Lng``,
  ``RelHomeAlt``) for the track, the current item from the ``MSG`` texts ArduCopter writes
  when it starts one (``Mission: N ...``; the ``CMD`` messages are not used: a log holds
  the whole mission as ``CMD`` at its start).
- **PX4 ULog** (pyulog): ``vehicle_global_position`` (``lat``, ``lon``),
  ``vehicle_local_position`` (``z``, NED) for the altitude, ``mission_result``
  (``seq_current``) for the current item.

Both logs are re-timed so that t = 0 at lift-off (relative altitude first above 0.5 m), like
the CSVs; their last sample is taken as the disarm.
"""

from __future__ import annotations

import csv
import gzip
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uavplan import geo
from uavplan.flight.errors import FlightError
from uavplan.flight.missions import Mission, Step

LIFTOFF_ALT_M = 0.5
SAME_PLACE_M = 1.0


class TraceReadError(FlightError):
    """A trace that cannot be read; the message names the file and the problem."""


@dataclass(frozen=True)
class Trace:
    """A flight: times (s from lift-off), WGS84 track (degrees), altitude above home (m),
    the mission item current at each sample."""

    t_s: NDArray[np.float64]
    lat: NDArray[np.float64]
    lon: NDArray[np.float64]
    rel_alt_m: NDArray[np.float64]
    mission_seq: NDArray[np.int64]
    source: str


def _from_columns(cols: dict[str, list[float]], source: str, retime: bool) -> Trace:
    t = np.asarray(cols["t_s"], np.float64)
    alt = np.asarray(cols["rel_alt_m"], np.float64)
    order = np.argsort(t, kind="stable")
    t, alt = t[order], alt[order]
    lat = np.asarray(cols["lat"], np.float64)[order]
    lon = np.asarray(cols["lon"], np.float64)[order]
    seq = np.asarray(cols["mission_seq"], np.float64)[order]
    if t.size < 2:
        raise TraceReadError(f"{source}: fewer than two samples")
    if retime:
        up = np.nonzero(alt > LIFTOFF_ALT_M)[0]
        if up.size == 0:
            raise TraceReadError(f"{source}: the vehicle never lifted off")
        t = t - t[up[0]]
    seq_i = np.where(np.isfinite(seq), seq, -1).astype(np.int64)
    return Trace(t, lat, lon, alt, seq_i, source)


def read_csv_trace(path: Path) -> Trace:
    """A trace in the SITL CSV layout (see the module docstring)."""
    need = ("t_s", "lat", "lon", "rel_alt_m", "mission_seq")
    cols: dict[str, list[float]] = {k: [] for k in need}
    opener = gzip.open if path.name.lower().endswith(".gz") else open
    with opener(path, "rt", newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        missing = [k for k in need if k not in (reader.fieldnames or [])]
        if missing:
            raise TraceReadError(f"{path.name}: missing column {missing[0]!r}")
        for n, row in enumerate(reader, start=2):
            try:
                for k in need:
                    cols[k].append(float(row[k]) if row[k] not in ("", None) else math.nan)
            except ValueError:
                raise TraceReadError(f"{path.name}: line {n}: not a number") from None
    return _from_columns(cols, path.name, retime=False)


_MISSION_TEXT = re.compile(r"^Mission: (\d+) ")


def read_dataflash(path: Path) -> Trace:
    """A trace from an ArduPilot DataFlash log (``.bin``), re-timed to lift-off."""
    try:
        from pymavlink import DFReader
    except ImportError:  # pragma: no cover - depends on the environment
        raise TraceReadError(
            "reading .bin logs needs pymavlink: pip install 'uavplan[mission]'"
        ) from None
    try:
        log: Any = DFReader.DFReader_binary(str(path))
    except Exception as exc:  # pymavlink raises bare exceptions on bad files
        raise TraceReadError(f"{path.name}: not a readable DataFlash log ({exc})") from None
    cols: dict[str, list[float]] = {
        k: [] for k in ("t_s", "lat", "lon", "rel_alt_m", "mission_seq")
    }
    seq = -1.0
    while True:
        try:
            m = log.recv_match(type=["POS", "MSG"])
        except Exception as exc:
            raise TraceReadError(f"{path.name}: damaged DataFlash log ({exc})") from None
        if m is None:
            break
        kind = m.get_type()
        if kind == "MSG":
            hit = _MISSION_TEXT.match(str(m.Message))
            if hit:
                seq = float(hit.group(1))
        else:
            cols["t_s"].append(float(m.TimeUS) * 1e-6)
            cols["lat"].append(float(m.Lat))
            cols["lon"].append(float(m.Lng))
            cols["rel_alt_m"].append(float(m.RelHomeAlt))
            cols["mission_seq"].append(seq)
    if not cols["t_s"]:
        raise TraceReadError(f"{path.name}: no POS messages")
    return _from_columns(cols, path.name, retime=True)


def read_ulog_trace(path: Path) -> Trace:
    """A trace from a PX4 ULog file, re-timed to lift-off."""
    try:
        from pyulog import ULog
    except ImportError:  # pragma: no cover - depends on the environment
        raise TraceReadError(
            "reading ULog files needs pyulog: pip install 'uavplan[fit]'"
        ) from None
    try:
        ulog: Any = ULog(
            str(path), ["vehicle_global_position", "vehicle_local_position", "mission_result"]
        )
    except Exception as exc:
        raise TraceReadError(f"{path.name}: not a readable ULog file ({exc})") from None
    topics = {d.name: d.data for d in ulog.data_list}
    for need in ("vehicle_global_position", "vehicle_local_position"):
        if need not in topics:
            raise TraceReadError(f"{path.name}: no {need} topic")
    g = topics["vehicle_global_position"]
    loc = topics["vehicle_local_position"]
    tg = np.asarray(g["timestamp"], np.float64) * 1e-6
    tl = np.asarray(loc["timestamp"], np.float64) * 1e-6
    alt = np.interp(tg, tl, -np.asarray(loc["z"], np.float64))
    if "mission_result" in topics:
        mr = topics["mission_result"]
        tm = np.asarray(mr["timestamp"], np.float64) * 1e-6
        sm = np.asarray(mr["seq_current"], np.float64)
        idx = np.searchsorted(tm, tg, side="right") - 1
        seq = np.where(idx >= 0, sm[np.clip(idx, 0, None)], -1.0)
    else:
        seq = np.full(tg.size, -1.0)
    cols = {
        "t_s": list(tg),
        "lat": list(np.asarray(g["lat"], np.float64)),
        "lon": list(np.asarray(g["lon"], np.float64)),
        "rel_alt_m": list(alt),
        "mission_seq": list(seq),
    }
    return _from_columns(cols, path.name, retime=True)


def read_trace(path: str | Path) -> Trace:
    """A trace by extension: ``.csv``, ``.bin`` (DataFlash) or ``.ulg`` (ULog)."""
    p = Path(path)
    if not p.is_file():
        raise TraceReadError(f"{p}: no such trace file")
    suffix = p.suffix.lower()
    if suffix == ".bin":
        return read_dataflash(p)
    if suffix == ".ulg":
        return read_ulog_trace(p)
    if suffix == ".csv" or p.name.lower().endswith(".csv.gz"):
        return read_csv_trace(p)
    raise TraceReadError(f"{p.name}: unknown trace type (expected .csv, .csv.gz, .bin or .ulg)")


@dataclass(frozen=True)
class StopEvent:
    """Arrival (within the acceptance radius) and departure (the next item became current)
    at one navigation step, in seconds from lift-off; NaN when it did not happen."""

    seq: int
    kind: str
    arrive_s: float
    depart_s: float
    stop: bool
    """Whether the vehicle comes to rest here (a hold, a loiter, the end of the route)."""


@dataclass(frozen=True)
class Events:
    """The timed events of a flight (seconds from lift-off)."""

    takeoff_s: float
    steps: tuple[StopEvent, ...]
    home_s: float
    landed_s: float


def is_stop(steps: list[Step], k: int) -> bool:
    """Whether step ``k`` (a waypoint or loiter) brings the vehicle to rest: a hold or a
    loiter, a next step that is not a waypoint (return, land, loiter) or at the same place,
    or no next step."""
    s = steps[k]
    if s.kind != "waypoint" or s.hold_s > 0 or k + 1 >= len(steps):
        return True
    n = steps[k + 1]
    if n.kind != "waypoint":
        return True
    return math.hypot(n.x_m - s.x_m, n.y_m - s.y_m) < SAME_PLACE_M


def flown_events(trace: Trace, mission: Mission, steps: list[Step], radius_m: float) -> Events:
    """The events of ``trace`` flying ``steps``: each arrival is the first sample within
    ``radius_m`` (m, horizontally) of the step's position after the previous departure (the
    closest sample if none comes that close); each departure the first sample whose current
    mission item is past the step; landing the last sample."""
    x, y = local_track(trace, mission)
    t, seq = trace.t_s, trace.mission_seq

    def first(mask: NDArray[np.bool_]) -> float:
        idx = np.nonzero(mask)[0]
        return float(t[idx[0]]) if idx.size else math.nan

    takeoff = first((seq > steps[0].seq) & (t >= 0))
    t_prev = takeoff
    px, py = 0.0, 0.0
    out: list[StopEvent] = []
    home = math.nan
    for k, s in enumerate(steps[1:], start=1):
        if not math.isfinite(t_prev):
            break
        d = np.hypot(x - s.x_m, y - s.y_m)
        after = t >= t_prev
        if s.kind in ("rtl", "land"):
            home = first(after & (d < radius_m))
            break
        if math.hypot(s.x_m - px, s.y_m - py) < SAME_PLACE_M:
            arrive = t_prev
        else:
            arrive = first(after & (d < radius_m))
            if not math.isfinite(arrive) and after.any():
                idx = np.nonzero(after)[0]
                arrive = float(t[idx[np.argmin(d[idx])]])
        depart = first((t >= arrive) & (seq > s.seq)) if math.isfinite(arrive) else math.nan
        out.append(StopEvent(s.seq, s.kind, arrive, depart, is_stop(steps, k)))
        t_prev, px, py = depart, s.x_m, s.y_m
    return Events(takeoff, tuple(out), home, float(t[-1]))


def local_track(trace: Trace, mission: Mission) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The trace's positions in metres East/North of the mission's home."""
    lat0, lon0 = mission.home
    x = np.empty(trace.t_s.size)
    y = np.empty(trace.t_s.size)
    for i, (la, lo) in enumerate(zip(trace.lat, trace.lon, strict=True)):
        x[i], y[i] = geo.to_local(float(la), float(lo), lat0, lon0)
    return x, y


def corner_passes(
    trace: Trace, mission: Mission, steps: list[Step], flown: Events
) -> list[tuple[float, float, float, float]]:
    """For each waypoint flown through without a stop: (turn angle in radians, slowest
    ground speed within 5 s of the closest approach in m/s, commanded speeds in and out in
    m/s). Speeds come from central differences of the track."""
    x, y = local_track(trace, mission)
    t = trace.t_s
    dt = np.gradient(t)
    dt[dt <= 0] = np.nan
    speed = np.hypot(np.gradient(x), np.gradient(y)) / dt
    by_seq = {e.seq: e for e in flown.steps}
    out = []
    prev = (0.0, 0.0)
    for k, s in enumerate(steps[1:], start=1):
        e = by_seq.get(s.seq)
        here = (s.x_m, s.y_m)
        if e is not None and not e.stop and k + 1 < len(steps) and math.isfinite(e.arrive_s):
            n = steps[k + 1]
            ax, ay = here[0] - prev[0], here[1] - prev[1]
            bx, by = n.x_m - here[0], n.y_m - here[1]
            na, nb = math.hypot(ax, ay), math.hypot(bx, by)
            if na > 0 and nb > 0:
                theta = math.acos(max(-1.0, min(1.0, (ax * bx + ay * by) / (na * nb))))
                near = (t > e.arrive_s - 5.0) & (t < e.arrive_s + 5.0) & np.isfinite(speed)
                if near.any():
                    out.append((theta, float(np.min(speed[near])), s.speed_ms, n.speed_ms))
        prev = here
    return out
