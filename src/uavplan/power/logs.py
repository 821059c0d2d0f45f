"""Fitting ``P(mass, speed)`` from real flight logs: PX4 ULog files and CMU-layout CSV.

- PX4 ULog (read with pyulog, ``pip install 'uavplan[fit]'``): battery voltage and current
  from ``battery_status`` (``voltage_v``, ``current_a``), velocity from
  ``vehicle_local_position`` (``vx``, ``vy``, ``vz``, NED, m/s); timestamps in microseconds.
  The payload of each log comes from the command line or from a sidecar JSON next to it
  (``LOG.json`` or ``LOG.ulg.json`` holding ``{"payload_kg": M}``).
- CSV in the column layout of the Carnegie Mellon DJI Matrice 100 package-delivery data set
  (Rodrigues et al. 2021, "In-flight positional and energy use data set of a DJI Matrice 100
  quadcopter for small package delivery", Scientific Data 8:155): ``time`` (s),
  ``battery_voltage`` (V), ``battery_current`` (A), ``velocity_x``, ``velocity_y``,
  ``velocity_z`` (m/s), ``payload`` (grams, as in the data set), ``flight`` (id), and others
  (``speed``, ``altitude``, ``route``, ...), which are ignored.

Cruise segments are found automatically: runs of samples, at least ``min_duration_s`` long,
where the horizontal speed stays within ``speed_tolerance_ms`` of the run's median and the
vertical speed within ``vertical_tolerance_ms`` of zero (steady, level flight; hover counts
as a segment at speed 0). Each segment gives one point: total mass, mean horizontal speed,
mean battery power ``V I``. :mod:`uavplan.power.poly`'s form is fitted to the points by least
squares; every 4th point (sorted by mass, speed) is held out first for the reported error.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uavplan.errors import FitError, require
from uavplan.jsonio import as_finite, read_json
from uavplan.power._params import round_sig

HOLDOUT_EVERY = 4


@dataclass(frozen=True)
class Segment:
    """A steady level cruise: total mass (kg), mean speed (m/s), mean power (W), duration (s)."""

    source: str
    mass_kg: float
    speed_ms: float
    power_w: float
    duration_s: float


def find_segments(
    t_s: NDArray[np.float64],
    speed_ms: NDArray[np.float64],
    vz_ms: NDArray[np.float64],
    power_w: NDArray[np.float64],
    *,
    mass_kg: float,
    source: str,
    min_duration_s: float = 5.0,
    speed_tolerance_ms: float = 0.3,
    vertical_tolerance_ms: float = 0.3,
) -> list[Segment]:
    """Steady level segments of one flight (samples in time order; see the module docstring).

    Speeds are smoothed over one second; a sample is steady when the smoothed speed changes
    by at most ``speed_tolerance_ms`` across that second and the smoothed vertical speed is
    within ``vertical_tolerance_ms`` of zero. Runs of steady samples at least
    ``min_duration_s`` long, whose smoothed speed varies by at most twice the tolerance once
    their first and last second (transients) are trimmed, are the segments.
    """
    out: list[Segment] = []
    n = t_s.size
    if n < 2:
        return out
    # judge steadiness on 1-second moving means (a single noisy sample must not split a leg)
    raw_speed = speed_ms
    width = max(1, round(1.0 / float(np.median(np.diff(t_s)))))
    speed_ms = _moving_mean(speed_ms, width)
    vz_ms = _moving_mean(vz_ms, width)
    # steady: the smoothed speed changes by at most the tolerance over one second
    ahead = np.minimum(np.arange(n) + width // 2, n - 1)
    behind = np.maximum(np.arange(n) - width // 2, 0)
    ok = (np.abs(speed_ms[ahead] - speed_ms[behind]) <= speed_tolerance_ms) & (
        np.abs(vz_ms) <= vertical_tolerance_ms
    )
    i = 0
    while i < n:
        if not ok[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and ok[j + 1]:
            j += 1
        keep = np.zeros(n, dtype=bool)
        keep[i : j + 1] = (t_s[i : j + 1] >= t_s[i] + 1.0) & (t_s[i : j + 1] <= t_s[j] - 1.0)
        steady = np.any(keep) and float(np.ptp(speed_ms[keep])) <= 2 * speed_tolerance_ms
        if t_s[j] - t_s[i] >= min_duration_s and steady:
            out.append(
                Segment(
                    source=source,
                    mass_kg=float(mass_kg),
                    speed_ms=float(np.mean(raw_speed[keep])),
                    power_w=float(np.mean(power_w[keep])),
                    duration_s=float(t_s[j] - t_s[i]),
                )
            )
        i = j + 1
    return out


def _moving_mean(x: NDArray[np.float64], width: int) -> NDArray[np.float64]:
    """Centred moving mean over ``width`` samples (shorter windows at the ends)."""
    c = np.concatenate([[0.0], np.cumsum(x)])
    idx = np.arange(x.size)
    lo = np.maximum(idx - width // 2, 0)
    hi = np.minimum(idx + width - width // 2, x.size)
    return np.asarray((c[hi] - c[lo]) / (hi - lo), np.float64)


def _require_pyulog() -> Any:
    return require("pyulog", "fit").ULog


def _sidecar_payload(path: Path) -> float | None:
    for cand in (path.with_suffix(".json"), path.with_name(path.name + ".json")):
        if cand.is_file():
            data = read_json(cand, FitError)
            payload = as_finite(data.get("payload_kg")) if isinstance(data, dict) else None
            if payload is None:
                raise FitError(f'{cand.name}: needs {{"payload_kg": number}}')
            return payload
    return None


def read_ulog(
    path: str | Path, payload_kg: float, empty_mass_kg: float, **kw: float
) -> list[Segment]:
    """Cruise segments of one PX4 ULog file at total mass ``empty_mass_kg + payload_kg``."""
    ulog_cls = _require_pyulog()
    p = Path(path)
    try:
        log = ulog_cls(str(p), ["battery_status", "vehicle_local_position"])
    except Exception as exc:  # pyulog raises many kinds on a bad file
        raise FitError(f"{p.name}: not a readable ULog file ({exc})") from None
    topics = {d.name: d.data for d in log.data_list if d.multi_id == 0}
    for name in ("battery_status", "vehicle_local_position"):
        if name not in topics:
            raise FitError(f"{p.name}: no {name} messages")
    bat = topics["battery_status"]
    pos = topics["vehicle_local_position"]
    for topic, fields in (
        ("battery_status", ("voltage_v", "current_a")),
        ("vehicle_local_position", ("vx", "vy", "vz")),
    ):
        data = bat if topic == "battery_status" else pos
        for f in fields:
            if f not in data:
                raise FitError(f"{p.name}: {topic} has no field {f}")
    tb = np.asarray(bat["timestamp"], np.float64) * 1e-6
    power = np.abs(
        np.asarray(bat["voltage_v"], np.float64) * np.asarray(bat["current_a"], np.float64)
    )
    tp = np.asarray(pos["timestamp"], np.float64) * 1e-6
    speed = np.hypot(np.asarray(pos["vx"], np.float64), np.asarray(pos["vy"], np.float64))
    vz = np.asarray(pos["vz"], np.float64)
    pw = np.interp(tp, tb, power)
    return find_segments(tp, speed, vz, pw, mass_kg=empty_mass_kg + payload_kg, source=p.name, **kw)


CMU_COLUMNS = (
    "time",
    "battery_voltage",
    "battery_current",
    "velocity_x",
    "velocity_y",
    "velocity_z",
    "payload",
    "flight",
)


def read_cmu_csv(path: str | Path, empty_mass_kg: float, **kw: float) -> list[Segment]:
    """Cruise segments of every flight in a CMU-layout CSV (payload column in grams)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise FitError(f"{p.name}: cannot read ({exc.strerror})") from None
    reader = csv.DictReader(text.splitlines())
    cols = set(reader.fieldnames or [])
    missing = [c for c in CMU_COLUMNS if c not in cols]
    if missing:
        raise FitError(f"{p.name}: missing column {missing[0]!r} (CMU Matrice 100 layout)")
    flights: dict[str, list[list[float]]] = {}
    for line, r in enumerate(reader, start=2):
        try:
            vals = [float(r[c]) for c in CMU_COLUMNS[:7]]
        except (TypeError, ValueError):
            raise FitError(f"{p.name} line {line}: not a number") from None
        flights.setdefault(str(r["flight"]), []).append(vals)
    out: list[Segment] = []
    for fid, rows in flights.items():
        a = np.array(rows)
        a = a[np.argsort(a[:, 0], kind="stable")]
        payloads = set(a[:, 6].tolist())
        if len(payloads) != 1:
            raise FitError(f"{p.name}: flight {fid} changes payload mid-flight")
        power = np.abs(a[:, 1] * a[:, 2])
        speed = np.hypot(a[:, 3], a[:, 4])
        out += find_segments(
            a[:, 0],
            speed,
            a[:, 5],
            power,
            mass_kg=empty_mass_kg + a[0, 6] / 1000.0,
            source=f"{p.name}#flight {fid}",
            **kw,
        )
    return out


def _basis(m: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.column_stack([v**j for j in range(4)] + [m * v**j for j in range(4)])


@dataclass(frozen=True)
class PolyFit:
    """Coefficients ``c[i][j]`` of ``m^i v^j`` (W) and the fit errors."""

    coefficients: tuple[tuple[float, ...], tuple[float, ...]]
    rmse_w: float
    heldout_mape_percent: float
    heldout_rmse_w: float
    n_segments: int
    n_heldout: int

    def predict(
        self, mass_kg: float | NDArray[np.float64], speed_ms: float | NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Power (W) at total mass (kg) and speed (m/s)."""
        m = np.atleast_1d(np.asarray(mass_kg, np.float64))
        v = np.atleast_1d(np.asarray(speed_ms, np.float64))
        m, v = np.broadcast_arrays(m, v)
        c = np.array(self.coefficients).ravel()
        return np.asarray(_basis(m.ravel(), v.ravel()) @ c, np.float64)


def fit_segments(segments: Sequence[Segment]) -> PolyFit:
    """Least squares of power on the poly basis; held-out error on every 4th segment."""
    if len(segments) < 10:
        raise FitError(
            f"found {len(segments)} cruise segments; need >= 10 (several speeds and payloads)"
        )
    seg = sorted(segments, key=lambda s: (s.mass_kg, s.speed_ms, s.source))
    m = np.array([s.mass_kg for s in seg])
    v = np.array([s.speed_ms for s in seg])
    pw = np.array([s.power_w for s in seg])
    if np.unique(np.round(m, 6)).size < 2:
        raise FitError("all logs have the same mass: need >= 2 payloads to fit the mass effect")
    held = np.arange(m.size) % HOLDOUT_EVERY == HOLDOUT_EVERY - 1
    x = _basis(m, v)
    coef_t, *_ = np.linalg.lstsq(x[~held], pw[~held], rcond=None)
    pred = x[held] @ coef_t
    mape = float(np.mean(np.abs(pred - pw[held]) / np.abs(pw[held]))) * 100.0
    rmse_h = float(np.sqrt(np.mean((pred - pw[held]) ** 2)))
    coef, *_ = np.linalg.lstsq(x, pw, rcond=None)
    c = [round_sig(float(ci)) for ci in coef]
    resid = x @ np.array(c) - pw
    return PolyFit(
        coefficients=(tuple(c[:4]), tuple(c[4:])),
        rmse_w=round_sig(float(np.sqrt(np.mean(resid**2))), 4),
        heldout_mape_percent=round_sig(mape, 4),
        heldout_rmse_w=round_sig(rmse_h, 4),
        n_segments=int(m.size),
        n_heldout=int(held.sum()),
    )


def logs_profile(
    fit: PolyFit,
    segments: Sequence[Segment],
    vehicle: Mapping[str, Any],
    *,
    command: str,
) -> dict[str, Any]:
    """A ``poly`` profile from the fit; ``vehicle`` gives the profile's other fields.

    The fit must be non-decreasing in mass over its speed range (the exact solver relies on
    it): otherwise :class:`FitError`.
    """
    speeds = [s.speed_ms for s in segments]
    masses = [s.mass_kg for s in segments]
    v_top = float(max(speeds))
    c = np.array(fit.coefficients)
    vg = np.linspace(0.0, v_top, 101)
    slope = sum(c[1][j] * vg**j for j in range(4))
    if np.any(slope < 0):
        raise FitError(
            "the fitted power falls with mass at some speed: the logs do not pin the mass"
            " effect down (add flights at more payloads)"
        )
    doc = {k: v for k, v in vehicle.items() if k != "power_model"}
    doc.setdefault(
        "v_min_ms",
        {
            "value": round_sig(max(min(s for s in speeds if s > 0.5), 0.5), 3),
            "unit": "m/s",
            "source": "slowest logged cruise",
        },
    )
    doc.setdefault(
        "v_max_ms", {"value": round_sig(v_top, 3), "unit": "m/s", "source": "fastest logged cruise"}
    )
    doc.setdefault(
        "max_takeoff_mass_kg",
        {"value": round_sig(max(masses), 6), "unit": "kg", "source": "heaviest logged flight"},
    )
    doc["power_model"] = {
        "type": "poly",
        "coefficients": [list(row) for row in fit.coefficients],
        "unit": "W: P = sum c[i][j] m^i v^j, m total mass in kg, v horizontal speed in m/s",
        "source": "least squares on cruise segments of the logs (see calibration)",
        "v_cap_ms": {
            "value": round_sig(v_top, 4),
            "unit": "m/s",
            "source": "fastest logged cruise: the fit is not extrapolated beyond",
        },
        "max_mass_kg": {
            "value": round_sig(max(masses), 6),
            "unit": "kg",
            "source": "heaviest logged flight",
        },
    }
    doc["calibration"] = {
        "command": command,
        "logs": sorted({s.source.split("#")[0] for s in segments}),
        "segments": fit.n_segments,
        "fit": {
            "method": "least squares, basis m^i v^j (i <= 1, j <= 3)",
            "rmse_w": fit.rmse_w,
            "heldout": {
                "rule": f"every {HOLDOUT_EVERY}th segment sorted by (mass, speed)",
                "segments": fit.n_heldout,
                "mape_percent": fit.heldout_mape_percent,
                "rmse_w": fit.heldout_rmse_w,
            },
            "validity": f"masses {min(masses):.3g}-{max(masses):.3g} kg, speeds 0-{v_top:.3g} m/s",
        },
    }
    return doc


def ulog_payloads(paths: Sequence[Path], payloads: Sequence[float]) -> list[float]:
    """Payload (kg) per log: one ``--payload-kg`` per log, one for all, or sidecars."""
    if payloads and len(payloads) not in (1, len(paths)):
        raise FitError(
            f"--payload-kg: give one value per log ({len(paths)}) or one for all,"
            f" got {len(payloads)}"
        )
    out = []
    for i, p in enumerate(paths):
        if payloads:
            val = payloads[i if len(payloads) > 1 else 0]
        else:
            side = _sidecar_payload(p)
            if side is None:
                raise FitError(f"{p.name}: no --payload-kg and no sidecar {p.stem}.json")
            val = side
        if not math.isfinite(val) or val < 0:
            raise FitError(f"--payload-kg: must be >= 0 kg, got {val}")
        out.append(float(val))
    return out
