"""ArduCopter's parameters that shape a mission's timing, and the flight model they give.

Defaults and meanings from ArduPilot's Copter parameter reference
(https://ardupilot.org/copter/docs/parameters.html), which is generated from the
``@Param`` blocks of the firmware source, e.g. ``libraries/AC_WPNav/AC_WPNav.cpp`` for the
``WPNAV_*`` group; the defaults match the parameter files of the shipped SITL traces.

Conventions of ArduCopter that the model follows: a ``NAV_WAYPOINT`` hold (param1) is stored
in whole seconds (truncated), the mission's first item is home, a ``DO_CHANGE_SPEED`` runs
when the navigation item before it completes, and RTL flies at ``RTL_SPEED`` (0: the last
speed commanded directly before it, else ``WPNAV_SPEED``), hovers ``RTL_LOIT_TIME`` over
home, then lands.
"""

from __future__ import annotations

from collections.abc import Mapping

from uavplan.flight.firmware import FirmwareParam
from uavplan.flight.params import FlightParams, FlightParamsError
from uavplan.flight.shipped import shipped_fit

_DOC = "https://ardupilot.org/copter/docs/parameters.html"
_WPNAV = f"{_DOC} (WPNAV_ group, libraries/AC_WPNav/AC_WPNav.cpp)"

PARAMETERS: tuple[FirmwareParam, ...] = (
    FirmwareParam("WPNAV_SPEED", 1000.0, "cm/s", "horizontal speed in missions", _WPNAV),
    FirmwareParam("WPNAV_ACCEL", 250.0, "cm/s^2", "horizontal acceleration", _WPNAV),
    FirmwareParam("WPNAV_JERK", 1.0, "m/s^3", "horizontal jerk of the S-curves", _WPNAV),
    FirmwareParam("WPNAV_RADIUS", 200.0, "cm", "a waypoint is reached within it", _WPNAV),
    FirmwareParam("WPNAV_SPEED_UP", 250.0, "cm/s", "climb speed in missions", _WPNAV),
    FirmwareParam("WPNAV_SPEED_DN", 150.0, "cm/s", "descent speed in missions", _WPNAV),
    FirmwareParam("WPNAV_ACCEL_Z", 100.0, "cm/s^2", "vertical acceleration", _WPNAV),
    FirmwareParam(
        "PSC_JERK_Z",
        5.0,
        "m/s^3",
        "vertical jerk of the position controller",
        f"{_DOC} (PSC_ group, libraries/AC_AttitudeControl/AC_PosControl.cpp)",
    ),
    FirmwareParam("LAND_SPEED", 50.0, "cm/s", "final descent speed", f"{_DOC} (LAND_SPEED)"),
    FirmwareParam(
        "LAND_SPEED_HIGH",
        0.0,
        "cm/s",
        "descent speed above LAND_ALT_LOW; 0: WPNAV_SPEED_DN",
        f"{_DOC} (LAND_SPEED_HIGH)",
    ),
    FirmwareParam(
        "LAND_ALT_LOW", 1000.0, "cm", "altitude where LAND_SPEED starts", f"{_DOC} (LAND_ALT_LOW)"
    ),
    FirmwareParam(
        "RTL_LOIT_TIME", 5000.0, "ms", "hover over home before landing", f"{_DOC} (RTL_LOIT_TIME)"
    ),
    FirmwareParam("RTL_SPEED", 0.0, "cm/s", "return speed; 0: WPNAV_SPEED", f"{_DOC} (RTL_SPEED)"),
)
"""The timing parameters, defaults of ArduCopter 4.x."""

DEFAULTS: dict[str, float] = {p.name: p.default for p in PARAMETERS}

FITTED_DEFAULTS: dict[str, float] = {
    "start_delay_s": 0.4,
    "settle_s": 0.3,
    "takeoff_extra_s": -0.3,
    "landing_extra_s": 3.5,
    "speed_ratio": 1.0,
    "corner_accel_m2s2": 3.4,
    "corner_jerk_ms3": 2.0,
    "speed_carry_s": 8.0,
}
"""Starting values of the quantities no parameter states; the shipped fit
(:mod:`uavplan.flight.shipped`) overrides them."""


def flight_params(
    firmware_params: Mapping[str, float] | None = None,
    fitted: Mapping[str, float] | None = None,
    *,
    altitude_m: float = 30.0,
    sources: Mapping[str, str] | None = None,
) -> FlightParams:
    """The flight model of an ArduCopter with ``firmware_params`` (firmware units; missing
    ones take their defaults, others are ignored) and the ``fitted`` quantities."""
    fw = dict(DEFAULTS)
    for k, v in (firmware_params or {}).items():
        if k in fw:
            fw[k] = float(v)
    fit = dict(FITTED_DEFAULTS)
    fit.update(shipped_fit("ardupilot"))
    for k, v in (fitted or {}).items():
        if k not in fit:
            raise FlightParamsError(f"flight.fitted.{k}: not a fitted quantity of ardupilot")
        fit[k] = float(v)
    descent = fw["LAND_SPEED_HIGH"] if fw["LAND_SPEED_HIGH"] > 0 else fw["WPNAV_SPEED_DN"]
    climb = fw["WPNAV_SPEED_UP"] / 100.0
    values = {
        "accel_ms2": fw["WPNAV_ACCEL"] / 100.0,
        "jerk_ms3": fw["WPNAV_JERK"],
        "radius_m": fw["WPNAV_RADIUS"] / 100.0,
        "speed_ratio": fit["speed_ratio"],
        "start_delay_s": fit["start_delay_s"],
        "settle_s": fit["settle_s"],
        "altitude_m": altitude_m,
        "liftoff_alt_m": 0.5,
        "climb_speed_ms": climb,
        "climb_accel_ms2": fw["WPNAV_ACCEL_Z"] / 100.0,
        "climb_jerk_ms3": fw["PSC_JERK_Z"],
        "tko_speed_ms": climb,
        "tko_alt_low_m": 0.0,
        "tko_alt_high_m": 0.0,
        "takeoff_extra_s": fit["takeoff_extra_s"],
        "descent_speed_ms": descent / 100.0,
        "land_speed_ms": fw["LAND_SPEED"] / 100.0,
        "land_alt_high_m": fw["LAND_ALT_LOW"] / 100.0,
        "land_alt_low_m": fw["LAND_ALT_LOW"] / 100.0,
        "landing_extra_s": fit["landing_extra_s"],
        "return_loiter_s": fw["RTL_LOIT_TIME"] / 1000.0,
        "return_speed_ms": fw["RTL_SPEED"] / 100.0,
        "default_speed_ms": fw["WPNAV_SPEED"] / 100.0,
        "hold_from_radius": 0.0,
        "hold_whole_s": 1.0,
        "corner_accel_m2s2": fit["corner_accel_m2s2"],
        "corner_jerk_ms3": fit["corner_jerk_ms3"],
        "speed_carry_s": fit["speed_carry_s"],
    }
    src = {p.name: p.source for p in PARAMETERS}
    src.update(sources or {})
    for k in FITTED_DEFAULTS:
        src.setdefault(k, "fitted to ArduCopter SITL traces (uavplan flight fit)")
    return FlightParams("ardupilot", values, fw, src)
