"""The flight model's parameters: one packed vector of SI quantities, shared by the compiled
phase formulas (:mod:`uavplan.flight.phases`), the energy formulas
(:mod:`uavplan.flight.energy`) and the mission predictor.

Each autopilot module (:mod:`uavplan.flight.ardupilot`, :mod:`uavplan.flight.px4`) maps its
firmware parameters (in the firmware's own units, with their documentation as source) onto
these quantities; the few that no firmware parameter states (settling at a stop, the delay
before a leg starts, the take-off and landing overheads, the corner acceleration) are fitted
to flight traces by :mod:`uavplan.flight.fit`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from uavplan.flight.errors import FlightError

FLIGHT_PARAMS: dict[str, tuple[str, str]] = {
    "accel_ms2": ("m/s^2", "horizontal acceleration limit of the jerk-limited profile"),
    "jerk_ms3": ("m/s^3", "horizontal jerk limit of the profile"),
    "radius_m": ("m", "waypoint acceptance radius: a stop counts as reached inside it"),
    "speed_ratio": ("1", "flown over commanded ground speed in cruise"),
    "start_delay_s": ("s", "from the end of a hold until the next leg starts to move"),
    "settle_s": ("s", "at a stop, from reaching it until the hold starts counting"),
    "altitude_m": ("m", "cruise altitude above home"),
    "liftoff_alt_m": ("m", "altitude at which the flight clock starts (lift-off)"),
    "climb_speed_ms": ("m/s", "climb speed in the take-off"),
    "climb_accel_ms2": ("m/s^2", "vertical acceleration limit in the take-off"),
    "climb_jerk_ms3": ("m/s^3", "vertical jerk limit in the take-off"),
    "tko_speed_ms": ("m/s", "initial climb speed near the ground, up to tko_alt_low_m"),
    "tko_alt_low_m": ("m", "altitude up to which the initial climb speed holds"),
    "tko_alt_high_m": ("m", "altitude from which the climb speed holds (linear between)"),
    "takeoff_extra_s": ("s", "take-off overhead beyond the climb profile"),
    "descent_speed_ms": ("m/s", "descent speed above land_alt_high_m"),
    "land_speed_ms": ("m/s", "final landing speed below land_alt_low_m"),
    "land_alt_high_m": ("m", "altitude where the slow-down to the landing speed starts"),
    "land_alt_low_m": ("m", "altitude below which the landing speed holds"),
    "landing_extra_s": ("s", "from touchdown until the vehicle disarms (land detection)"),
    "return_loiter_s": ("s", "hover over home before the descent (return-to-launch)"),
    "return_speed_ms": ("m/s", "speed of a return-to-launch leg; 0: the last commanded"),
    "default_speed_ms": ("m/s", "the firmware's mission speed when none is commanded"),
    "hold_whole_s": ("1", "1 when the firmware stores a hold as whole seconds (truncated)"),
    "hold_from_radius": ("1", "1 when a hold counts from entering the radius, 0 from rest"),
    "corner_accel_m2s2": ("m^2/s^2", "corner speed^2 x (1/sin(half interior angle) - 1)"),
    "corner_jerk_ms3": ("m/s^3", "jerk of the speed changes into and out of a corner"),
    "speed_carry_s": ("s", "a new speed takes hold this long into a leg planned ahead; 0: at once"),
}
"""Name -> (unit, meaning) of every flight-model quantity, in packing order."""

NAMES: tuple[str, ...] = tuple(FLIGHT_PARAMS)
(
    ACCEL,
    JERK,
    RADIUS,
    SPEED_RATIO,
    START_DELAY,
    SETTLE,
    ALTITUDE,
    LIFTOFF_ALT,
    CLIMB_SPEED,
    CLIMB_ACCEL,
    CLIMB_JERK,
    TKO_SPEED,
    TKO_ALT_LOW,
    TKO_ALT_HIGH,
    TAKEOFF_EXTRA,
    DESCENT_SPEED,
    LAND_SPEED,
    LAND_ALT_HIGH,
    LAND_ALT_LOW,
    LANDING_EXTRA,
    RETURN_LOITER,
    RETURN_SPEED,
    DEFAULT_SPEED,
    HOLD_WHOLE,
    HOLD_FROM_RADIUS,
    CORNER_ACCEL,
    CORNER_JERK,
    SPEED_CARRY,
) = range(len(NAMES))

_POSITIVE = (
    "accel_ms2",
    "jerk_ms3",
    "speed_ratio",
    "climb_speed_ms",
    "tko_speed_ms",
    "default_speed_ms",
    "climb_accel_ms2",
    "climb_jerk_ms3",
    "descent_speed_ms",
    "land_speed_ms",
    "corner_accel_m2s2",
    "corner_jerk_ms3",
)
FITTED = (
    "start_delay_s",
    "settle_s",
    "takeoff_extra_s",
    "landing_extra_s",
    "speed_ratio",
    "corner_accel_m2s2",
    "corner_jerk_ms3",
    "speed_carry_s",
)
"""Quantities no firmware parameter states; :func:`uavplan.flight.fit.fit` estimates them."""


class FlightParamsError(FlightError):
    """Flight parameters that cannot be used; the message names the field."""


@dataclass(frozen=True)
class FlightParams:
    """The flight model of one vehicle on one autopilot.

    Attributes
    ----------
    firmware: ``ardupilot`` or ``px4``: whose conventions the values follow.
    values: every quantity of :data:`FLIGHT_PARAMS` in SI units.
    firmware_params: the firmware parameters they came from (firmware units).
    sources: where each firmware parameter's meaning and default is documented, or how a
        fitted quantity was fitted.
    """

    firmware: str
    values: Mapping[str, float]
    firmware_params: Mapping[str, float]
    sources: Mapping[str, str]

    def __post_init__(self) -> None:
        missing = [k for k in NAMES if k not in self.values]
        if missing:
            raise FlightParamsError(f"flight.{missing[0]}: missing")
        unknown = [k for k in self.values if k not in FLIGHT_PARAMS]
        if unknown:
            raise FlightParamsError(f"flight.{unknown[0]}: unknown quantity")
        for k in NAMES:
            v = self.values[k]
            if not math.isfinite(v):
                raise FlightParamsError(f"flight.{k}: must be a finite number")
            if k in _POSITIVE and v <= 0:
                raise FlightParamsError(f"flight.{k}: must be positive, got {v:g}")
            if k not in _POSITIVE and k != "takeoff_extra_s" and v < 0:
                raise FlightParamsError(f"flight.{k}: must not be negative, got {v:g}")

    def packed(self) -> NDArray[np.float64]:
        """The read-only vector the compiled formulas take (order of :data:`NAMES`)."""
        vec = np.array([float(self.values[k]) for k in NAMES], dtype=np.float64)
        vec.setflags(write=False)
        return vec

    def with_values(self, **changes: float) -> FlightParams:
        """A copy with some quantities replaced (SI units)."""
        values = dict(self.values)
        values.update(changes)
        return FlightParams(self.firmware, values, self.firmware_params, self.sources)

    def to_dict(self) -> dict[str, object]:
        """JSON form: firmware, quantities with units, firmware parameters, sources."""
        return {
            "firmware": self.firmware,
            "quantities": {
                k: {"value": float(self.values[k]), "unit": FLIGHT_PARAMS[k][0]} for k in NAMES
            },
            "firmware_params": {k: float(v) for k, v in self.firmware_params.items()},
            "sources": dict(self.sources),
        }
