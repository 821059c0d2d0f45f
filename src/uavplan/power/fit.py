"""The paper's pipeline: thrust traces -> piecewise-linear fit -> current curve -> profile.

1. Traces (:mod:`uavplan.power.simulate`, or a user's own CSV with columns ``mass_kg`` (or
   ``empty_mass_kg`` + ``payload_kg``), ``speed_ms`` and ``thrust_fraction``).
2. Piecewise-linear least squares of the thrust fraction on total mass ``m`` (kg) and speed
   ``v`` (m/s): ``f = a0 + a_m m + a_v v + a_mv m v + sum_k b_k max(0, v - v_k) +
   sum_j c_j max(0, m - m_j)``. The knots are chosen among the interior trace speeds (up to
   three) and masses (up to one) by 5-fold cross-validation, among fits that are non-decreasing
   in mass and in speed (the solvers and the maximum-speed bisection rely on both). Every 4th
   trace (in sorted order) is held out first: the held-out MAPE is that of a fit on the other
   traces, with the same knot choice procedure.
3. The thrust fraction maps to current through a measured thrust-to-current curve (piecewise-
   linear interpolation), and current to power through the battery voltage.
4. The result is a ``thrust_current`` profile JSON with the fit errors and the checksums of
   its inputs; the same inputs give the same bytes.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uavplan.errors import FitError  # also importable from here, its former home
from uavplan.jsonio import read_json
from uavplan.power._params import round_sig

HOLDOUT_EVERY = 4
CV_FOLDS = 5
MAX_SPEED_KNOTS = 3
MAX_MASS_KNOTS = 1


def sha256_bytes(data: bytes) -> str:
    """Hex SHA-256 of bytes."""
    return hashlib.sha256(data).hexdigest()


def _read_csv(path: Path, option: str) -> tuple[bytes, list[dict[str, str]]]:
    """The bytes of a CSV file with a header (for its checksum) and its rows; a file that
    cannot be read is a :class:`FitError` naming the command-line ``option``."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise FitError(f"{option}: cannot read {path} ({exc.strerror})") from None
    return raw, list(csv.DictReader(raw.decode("utf-8").splitlines()))


@dataclass(frozen=True)
class Traces:
    """Thrust traces: total mass (kg), speed (m/s), thrust fraction (0..1), per row."""

    mass_kg: NDArray[np.float64]
    speed_ms: NDArray[np.float64]
    thrust_fraction: NDArray[np.float64]
    sha256: str
    name: str


def read_traces(path: str | Path) -> Traces:
    """Read a traces CSV (see the module docstring for its columns)."""
    p = Path(path)
    raw, rows = _read_csv(p, "--traces")
    if not rows:
        raise FitError(f"--traces: {p.name} has no rows")
    cols = set(rows[0])
    need = {"speed_ms", "thrust_fraction"}
    if not need <= cols or not ("mass_kg" in cols or {"empty_mass_kg", "payload_kg"} <= cols):
        raise FitError(
            f"--traces: {p.name} needs columns mass_kg (or empty_mass_kg and payload_kg),"
            " speed_ms and thrust_fraction"
        )
    m, v, f = [], [], []
    for i, r in enumerate(rows, start=2):
        try:
            mass = (
                float(r["mass_kg"])
                if "mass_kg" in r
                else float(r["empty_mass_kg"]) + float(r["payload_kg"])
            )
            vals = (mass, float(r["speed_ms"]), float(r["thrust_fraction"]))
        except (TypeError, ValueError):
            raise FitError(f"--traces: {p.name} line {i}: not a number") from None
        if not all(math.isfinite(x) for x in vals) or vals[0] <= 0 or vals[1] < 0:
            raise FitError(f"--traces: {p.name} line {i}: mass must be > 0, speed >= 0")
        m.append(vals[0])
        v.append(vals[1])
        f.append(vals[2])
    if len(set(v)) < 2 or len(set(m)) < 2 or len(rows) < 8:
        raise FitError(f"--traces: {p.name} needs >= 2 speeds, >= 2 masses and >= 8 rows")
    return Traces(np.array(m), np.array(v), np.array(f), sha256=sha256_bytes(raw), name=p.name)


@dataclass(frozen=True)
class CurrentCurve:
    """A measured thrust-to-current curve: thrust fraction (increasing) -> current (A)."""

    thrust_fraction: tuple[float, ...]
    current_a: tuple[float, ...]
    max_thrust_g: float | None
    sha256: str
    name: str


def read_current_curve(path: str | Path) -> CurrentCurve:
    """Read a curve CSV: columns ``current_a`` and ``thrust_fraction`` or ``thrust_g`` (then
    the fraction is thrust over the largest measured thrust)."""
    p = Path(path)
    raw, rows = _read_csv(p, "--current-curve")
    if not rows or "current_a" not in rows[0]:
        raise FitError(f"--current-curve: {p.name} needs a current_a column and rows")
    key = "thrust_fraction" if "thrust_fraction" in rows[0] else "thrust_g"
    if key not in rows[0]:
        raise FitError(f"--current-curve: {p.name} needs a thrust_fraction or thrust_g column")
    try:
        x = [float(r[key]) for r in rows]
        y = [float(r["current_a"]) for r in rows]
    except (TypeError, ValueError):
        raise FitError(f"--current-curve: {p.name}: not a number") from None
    max_g = None
    if key == "thrust_g":
        max_g = max(x)
        if max_g <= 0:
            raise FitError(f"--current-curve: {p.name}: thrust_g must reach above 0")
        x = [xi / max_g for xi in x]
    if any(b <= a for a, b in itertools.pairwise(x)) or len(x) < 2:
        raise FitError(f"--current-curve: {p.name}: thrust must increase strictly, >= 2 rows")
    if any(b < a for a, b in itertools.pairwise(y)):
        raise FitError(f"--current-curve: {p.name}: current must not fall as thrust grows")
    return CurrentCurve(
        tuple(round_sig(xi) for xi in x), tuple(y), max_g, sha256=sha256_bytes(raw), name=p.name
    )


def _design(
    m: NDArray[np.float64],
    v: NDArray[np.float64],
    vk: Sequence[float],
    mk: Sequence[float],
) -> NDArray[np.float64]:
    cols = [np.ones_like(m), m, v, m * v]
    cols += [np.maximum(v - k, 0.0) for k in vk]
    cols += [np.maximum(m - k, 0.0) for k in mk]
    return np.column_stack(cols)


def _lstsq(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    return np.asarray(coef, dtype=np.float64)


def _monotone(
    coef: NDArray[np.float64],
    vk: Sequence[float],
    mk: Sequence[float],
    m_range: tuple[float, float],
    v_top: float,
) -> bool:
    """Non-decreasing in mass and speed over masses m_range and speeds 0..v_top."""
    mg = np.linspace(m_range[0], m_range[1], 25)
    vg = np.linspace(0.0, v_top, 41)
    mm, vv = np.meshgrid(mg, vg, indexing="ij")
    f = _design(mm.ravel(), vv.ravel(), vk, mk) @ coef
    f = f.reshape(mm.shape)
    return bool(np.all(np.diff(f, axis=0) >= -1e-12) and np.all(np.diff(f, axis=1) >= -1e-12))


def _interior(values: NDArray[np.float64]) -> list[float]:
    u = sorted({float(x) for x in values})
    return u[1:-1]


@dataclass(frozen=True)
class PiecewiseFit:
    """A fitted thrust fraction: coefficients, knots and errors (fractions of max thrust)."""

    intercept: float
    mass_coef: float
    speed_coef: float
    mass_speed_coef: float
    speed_knots: tuple[tuple[float, float], ...]
    mass_knots: tuple[tuple[float, float], ...]
    rmse: float
    max_abs_error: float
    cv_rmse: float
    heldout_mape_percent: float
    heldout_rmse: float
    n_traces: int
    n_heldout: int

    def predict(self, mass_kg: ArrayLikeF, speed_ms: ArrayLikeF) -> NDArray[np.float64]:
        """Thrust fraction at total mass (kg) and speed (m/s)."""
        m = np.asarray(mass_kg, np.float64)
        v = np.asarray(speed_ms, np.float64)
        f = self.intercept + self.mass_coef * m + self.speed_coef * v + self.mass_speed_coef * m * v
        for k, c in self.speed_knots:
            f = f + c * np.maximum(v - k, 0.0)
        for k, c in self.mass_knots:
            f = f + c * np.maximum(m - k, 0.0)
        return np.asarray(f, np.float64)


ArrayLikeF = float | NDArray[np.float64]


def _select_knots(
    m: NDArray[np.float64],
    v: NDArray[np.float64],
    f: NDArray[np.float64],
    m_range: tuple[float, float],
    v_top: float,
) -> tuple[tuple[float, ...], tuple[float, ...], float]:
    """Knots of least 5-fold CV RMSE among monotone fits; ties go to fewer knots."""
    v_cand = _interior(v)
    m_cand = _interior(m)
    options: list[tuple[tuple[float, ...], tuple[float, ...]]] = []
    for nv in range(min(MAX_SPEED_KNOTS, len(v_cand)) + 1):
        for nm in range(min(MAX_MASS_KNOTS, len(m_cand)) + 1):
            for vk in itertools.combinations(v_cand, nv):
                for mk in itertools.combinations(m_cand, nm):
                    options.append((vk, mk))
    options.sort(key=lambda o: (len(o[0]) + len(o[1]), o))
    folds = np.arange(m.size) % CV_FOLDS
    best: tuple[float, tuple[float, ...], tuple[float, ...]] | None = None
    for vk, mk in options:
        x = _design(m, v, vk, mk)
        if x.shape[1] > m.size - m.size // CV_FOLDS - 1:
            continue
        coef_all = _lstsq(x, f)
        if not _monotone(coef_all, vk, mk, m_range, v_top):
            continue
        sq = 0.0
        for k in range(CV_FOLDS):
            tr = folds != k
            coef = _lstsq(x[tr], f[tr])
            sq += float(np.sum((x[~tr] @ coef - f[~tr]) ** 2))
        cv = math.sqrt(sq / m.size)
        if best is None or cv < best[0] * (1 - 1e-9) - 1e-12:
            best = (cv, vk, mk)
    if best is None:
        raise FitError("--traces: no monotone piecewise-linear fit (is thrust falling with speed?)")
    return best[1], best[2], best[0]


def fit_thrust_fraction(
    traces: Traces, *, m_range: tuple[float, float] | None = None, v_top: float | None = None
) -> PiecewiseFit:
    """Fit the thrust fraction of the traces (module docstring, step 2).

    ``m_range`` (kg) and ``v_top`` (m/s) bound the region where the fit must be monotone
    (default: the traces' masses and speeds 0..max).
    """
    order = np.lexsort((traces.speed_ms, traces.mass_kg))
    m = traces.mass_kg[order]
    v = traces.speed_ms[order]
    f = traces.thrust_fraction[order]
    mr = m_range if m_range is not None else (float(m.min()), float(m.max()))
    vt = v_top if v_top is not None else float(v.max())
    held = np.arange(m.size) % HOLDOUT_EVERY == HOLDOUT_EVERY - 1
    # held-out error: the whole procedure (knot choice included) on the other traces
    vk_t, mk_t, _ = _select_knots(m[~held], v[~held], f[~held], mr, vt)
    coef_t = _lstsq(_design(m[~held], v[~held], vk_t, mk_t), f[~held])
    pred_h = _design(m[held], v[held], vk_t, mk_t) @ coef_t
    mape = float(np.mean(np.abs(pred_h - f[held]) / np.abs(f[held]))) * 100.0
    rmse_h = float(np.sqrt(np.mean((pred_h - f[held]) ** 2)))
    # the shipped fit: all traces
    vk, mk, cv = _select_knots(m, v, f, mr, vt)
    coef = np.array([round_sig(c) for c in _lstsq(_design(m, v, vk, mk), f)])
    resid = _design(m, v, vk, mk) @ coef - f
    n_v = len(vk)
    return PiecewiseFit(
        intercept=float(coef[0]),
        mass_coef=float(coef[1]),
        speed_coef=float(coef[2]),
        mass_speed_coef=float(coef[3]),
        speed_knots=tuple((float(k), float(c)) for k, c in zip(vk, coef[4 : 4 + n_v], strict=True)),
        mass_knots=tuple((float(k), float(c)) for k, c in zip(mk, coef[4 + n_v :], strict=True)),
        rmse=round_sig(float(np.sqrt(np.mean(resid**2))), 4),
        max_abs_error=round_sig(float(np.max(np.abs(resid))), 4),
        cv_rmse=round_sig(cv, 4),
        heldout_mape_percent=round_sig(mape, 4),
        heldout_rmse=round_sig(rmse_h, 4),
        n_traces=int(m.size),
        n_heldout=int(held.sum()),
    )


def _num(node: Any) -> float:
    return float(node["value"] if isinstance(node, Mapping) else node)


def build_profile(
    fit: PiecewiseFit,
    curve: CurrentCurve,
    vehicle: Mapping[str, Any],
    *,
    traces: Traces,
    command: str,
    curve_source: str,
) -> dict[str, Any]:
    """A ``thrust_current`` profile: the vehicle data, the fit and its calibration record.

    ``vehicle`` is a profile without its power model, whose ``power_model`` section holds
    only ``voltage_v``, ``current_scale``, ``max_thrust_fraction`` and ``v_cap_ms``.
    """
    doc = {k: v for k, v in vehicle.items() if k != "power_model"}
    pm_in = dict(vehicle.get("power_model", {}))
    for key in ("voltage_v",):
        if key not in pm_in:
            raise FitError(f"--vehicle: power_model.{key} missing")
    pm: dict[str, Any] = {
        "type": "thrust_current",
        "thrust_fraction": {
            "intercept": fit.intercept,
            "mass_coef": fit.mass_coef,
            "speed_coef": fit.speed_coef,
            "mass_speed_coef": fit.mass_speed_coef,
            "speed_knots": [list(k) for k in fit.speed_knots],
            "mass_knots": [list(k) for k in fit.mass_knots],
            "unit": "fraction of one motor's maximum thrust; mass m in kg, speed v in m/s",
            "source": f"piecewise-linear least squares on {traces.name} (see calibration)",
        },
        "current_curve": {
            "thrust_fraction": list(curve.thrust_fraction),
            "current_a": list(curve.current_a),
            "unit": "thrust fraction (1) -> total current (A)",
            "source": curve_source,
        },
    }
    for key in ("max_thrust_fraction", "voltage_v", "current_scale", "v_cap_ms"):
        if key in pm_in:
            pm[key] = pm_in[key]
    doc["power_model"] = pm
    doc["calibration"] = {
        "command": command,
        "traces": {"file": traces.name, "sha256": traces.sha256, "rows": fit.n_traces},
        "current_curve": {
            "file": curve.name,
            "sha256": curve.sha256,
            "max_thrust_g": curve.max_thrust_g,
        },
        "fit": {
            "method": "piecewise-linear least squares; knots by 5-fold cross-validation among"
            " fits non-decreasing in mass and speed",
            "rmse_thrust_fraction": fit.rmse,
            "max_abs_error_thrust_fraction": fit.max_abs_error,
            "cv_rmse_thrust_fraction": fit.cv_rmse,
            "heldout": {
                "rule": f"every {HOLDOUT_EVERY}th trace sorted by (mass, speed)",
                "traces": fit.n_heldout,
                "mape_percent": fit.heldout_mape_percent,
                "rmse_thrust_fraction": fit.heldout_rmse,
            },
            "validity": (
                f"masses {traces.mass_kg.min():g}-{traces.mass_kg.max():g} kg, speeds"
                f" {traces.speed_ms.min():g}-{traces.speed_ms.max():g} m/s"
                + ("" if traces.speed_ms.min() == 0 else "; hover (speed 0) is extrapolated")
            ),
        },
    }
    return doc


def fit_profile(
    traces_path: str | Path,
    curve_path: str | Path,
    vehicle_path: str | Path,
    *,
    command: str,
    overrides: Mapping[str, float] | None = None,
    curve_source: str | None = None,
) -> dict[str, Any]:
    """Steps 2-4 on files: traces CSV, current-curve CSV, vehicle JSON -> profile document."""
    traces = read_traces(traces_path)
    curve = read_current_curve(curve_path)
    vp = Path(vehicle_path)
    vehicle = read_json(vp, FitError)
    if not isinstance(vehicle, dict):
        raise FitError(f"--vehicle: {vp.name} must be a JSON object")
    if not isinstance(vehicle.get("power_model", {}), Mapping):
        raise FitError(f"--vehicle: {vp.name}: power_model must be an object")
    pm = dict(vehicle.get("power_model", {}))
    for k, val in (overrides or {}).items():
        pm[k] = {"value": val, "unit": "", "source": "command line"}
    vehicle = {**vehicle, "power_model": pm}
    try:
        m_lo = _num(vehicle["empty_mass_kg"])
        m_hi = _num(vehicle["max_takeoff_mass_kg"])
    except (KeyError, TypeError, ValueError, OverflowError):
        raise FitError(
            f"--vehicle: {vp.name} needs empty_mass_kg and max_takeoff_mass_kg"
        ) from None
    lo = min(m_lo, float(traces.mass_kg.min()))
    hi = max(float(traces.mass_kg.max()), lo + 1e-6)
    fit = fit_thrust_fraction(traces, m_range=(lo, min(hi, max(m_hi, lo + 1e-6))))
    source = curve_source or str(vehicle.get("current_curve_source", curve.name))
    doc = build_profile(fit, curve, vehicle, traces=traces, command=command, curve_source=source)
    doc.pop("current_curve_source", None)
    return doc
