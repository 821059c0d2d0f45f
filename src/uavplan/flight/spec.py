"""A problem's flight timing: which autopilot's flight model judges the plan, at what cruise
altitude, with what least hover at a stop.

In a problem file::

    "timing": "flight",
    "flight": {"firmware": "ardupilot", "altitude_m": 30, "min_hold_s": 2,
               "params": {"WPNAV_ACCEL": 250}, "fitted": {"settle_s": 0.3}}

``firmware`` is required; ``altitude_m`` (default 30 m) and ``min_hold_s`` (default 2 s)
must match the mission the plan is exported as; ``params`` (firmware parameters, firmware
units) and ``fitted`` (fitted quantities) override the defaults and the shipped fit
(:mod:`uavplan.flight.ardupilot`, :mod:`uavplan.flight.px4`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from uavplan.flight.errors import FlightError
from uavplan.flight.params import FlightParams

TIMINGS = ("cruise", "flight")
"""``cruise``: the paper's ``l / V`` legs and service-time hovers; ``flight``: the flight model."""
_KEYS = {"firmware", "altitude_m", "min_hold_s", "params", "fitted"}


@dataclass(frozen=True)
class FlightSpec:
    """The flight model that judges a plan under ``flight`` timing.

    Attributes
    ----------
    firmware: ``ardupilot`` or ``px4``.
    altitude_m: cruise altitude above home (m), the mission's.
    min_hold_s: least hover at a stop (s), the mission's ``--min-hold``.
    params: the resolved flight model.
    firmware_params, fitted: the overrides as given (for the problem's JSON form).
    """

    firmware: str
    altitude_m: float
    min_hold_s: float
    params: FlightParams = field(repr=False)
    firmware_params: Mapping[str, float] = field(default_factory=dict)
    fitted: Mapping[str, float] = field(default_factory=dict)

    def hover_s(self, service_s: float) -> float:
        """The hover (s) at a stop with ``service_s``: ``max(service_s, min_hold_s)``, rounded
        up to whole seconds where the firmware stores holds so (the mission's loiter)."""
        h = max(service_s, self.min_hold_s)
        if self.params.values["hold_whole_s"] > 0.5:
            return float(math.ceil(h - 1e-9))
        return h

    def to_dict(self) -> dict[str, Any]:
        """The problem file's ``flight`` object."""
        out: dict[str, Any] = {
            "firmware": self.firmware,
            "altitude_m": self.altitude_m,
            "min_hold_s": self.min_hold_s,
        }
        if self.firmware_params:
            out["params"] = dict(self.firmware_params)
        if self.fitted:
            out["fitted"] = dict(self.fitted)
        return out

    def describe(self) -> dict[str, Any]:
        """For plan JSON: the spec and every quantity of the model that judged the plan."""
        return {
            **self.to_dict(),
            "quantities": {k: float(v) for k, v in self.params.values.items()},
        }


def _numbers(x: Any, where: str) -> dict[str, float]:
    if not isinstance(x, Mapping):
        raise FlightError(f"{where}: must be an object of numbers")
    out = {}
    for k, v in x.items():
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise FlightError(f"{where}.{k}: must be a finite number, got {v!r}")
        out[str(k)] = float(v)
    return out


def spec_from_json(data: Any) -> FlightSpec:
    """The ``flight`` object of a problem file. Raises :class:`FlightError` naming the field."""
    from uavplan.flight.fit import model_for

    if not isinstance(data, Mapping):
        raise FlightError("flight: must be an object with firmware (ardupilot or px4)")
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise FlightError(f"flight.{unknown[0]}: unknown field")
    fw = data.get("firmware")
    if fw not in ("ardupilot", "px4"):
        raise FlightError(
            f"flight.firmware: {'missing' if fw is None else repr(fw)}; give ardupilot or px4"
            " (the autopilot whose flight model judges the plan)"
        )
    nums = _numbers({k: data[k] for k in ("altitude_m", "min_hold_s") if k in data}, "flight")
    alt = nums.get("altitude_m", 30.0)
    hold = nums.get("min_hold_s", 2.0)
    if not 0 < alt < 10000:
        raise FlightError(f"flight.altitude_m: must be in (0, 10000) m, got {alt:g}")
    if not 0 <= hold < 3600:
        raise FlightError(f"flight.min_hold_s: must be in [0, 3600) s, got {hold:g}")
    fw_params = _numbers(data.get("params", {}), "flight.params")
    fitted = _numbers(data.get("fitted", {}), "flight.fitted")
    params = model_for(str(fw), fw_params, fitted, altitude_m=alt)
    return FlightSpec(str(fw), alt, hold, params, fw_params, fitted)
