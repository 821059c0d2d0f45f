"""PX4's multicopter parameters that shape a mission's timing, and the flight model they give.

Defaults and meanings from PX4's parameter reference
(https://docs.px4.io/main/en/advanced_config/parameter_reference.html) and, for the
jerk-limited trajectory, "MC Jerk-limited Type Trajectory"
(https://docs.px4.io/main/en/config_mc/mc_jerk_limited_type_trajectory.html). ``NAV_ACC_RAD``
is 10 m in the generic reference; multicopters set 2 m (``ROMFS/px4fmu_common/init.d/
rc.mc_defaults``), as the shipped SITL trace's parameter file shows.

Conventions of PX4 that the model follows: holds are decimal seconds; the mission has no home
item (take-off first); near the ground the take-off climbs at ``MPC_TKO_SPEED``, rising to
``MPC_Z_V_AUTO_UP`` between ``MPC_LAND_ALT2`` and ``MPC_LAND_ALT1`` (the same band slows the
landing from ``MPC_Z_V_AUTO_DN`` to ``MPC_LAND_SPEED``); a ``NAV_RETURN_TO_LAUNCH`` item
switches to Return mode, which flies at ``MPC_XY_CRUISE`` and waits ``RTL_LAND_DELAY``
before landing.
"""

from __future__ import annotations

from collections.abc import Mapping

from uavplan.flight.firmware import FirmwareParam
from uavplan.flight.params import FlightParams, FlightParamsError
from uavplan.flight.shipped import shipped_fit

_REF = "https://docs.px4.io/main/en/advanced_config/parameter_reference.html"
_JERK = "https://docs.px4.io/main/en/config_mc/mc_jerk_limited_type_trajectory.html"

PARAMETERS: tuple[FirmwareParam, ...] = (
    FirmwareParam(
        "MPC_XY_CRUISE", 5.0, "m/s", "horizontal mission speed", f"{_REF} (MPC_XY_CRUISE)"
    ),
    FirmwareParam("MPC_ACC_HOR", 3.0, "m/s^2", "horizontal acceleration", f"{_JERK}; {_REF}"),
    FirmwareParam("MPC_JERK_AUTO", 4.0, "m/s^3", "jerk in auto modes", f"{_JERK}; {_REF}"),
    FirmwareParam(
        "NAV_ACC_RAD",
        2.0,
        "m",
        "waypoint acceptance radius",
        f"{_REF} (NAV_ACC_RAD); 2 m for multicopters in rc.mc_defaults",
    ),
    FirmwareParam(
        "MPC_Z_V_AUTO_UP", 3.0, "m/s", "climb speed in auto modes", f"{_REF} (MPC_Z_V_AUTO_UP)"
    ),
    FirmwareParam(
        "MPC_Z_V_AUTO_DN", 1.5, "m/s", "descent speed in auto modes", f"{_REF} (MPC_Z_V_AUTO_DN)"
    ),
    FirmwareParam(
        "MPC_ACC_UP_MAX", 4.0, "m/s^2", "vertical acceleration upwards", f"{_REF} (MPC_ACC_UP_MAX)"
    ),
    FirmwareParam("MPC_TKO_SPEED", 1.5, "m/s", "take-off climb speed", f"{_REF} (MPC_TKO_SPEED)"),
    FirmwareParam(
        "MPC_LAND_SPEED",
        0.7,
        "m/s",
        "landing speed below MPC_LAND_ALT2",
        f"{_REF} (MPC_LAND_SPEED)",
    ),
    FirmwareParam(
        "MPC_LAND_ALT1",
        10.0,
        "m",
        "altitude where the landing slow-down starts",
        f"{_REF} (MPC_LAND_ALT1)",
    ),
    FirmwareParam(
        "MPC_LAND_ALT2",
        5.0,
        "m",
        "altitude below which MPC_LAND_SPEED holds",
        f"{_REF} (MPC_LAND_ALT2)",
    ),
    FirmwareParam(
        "RTL_LAND_DELAY",
        0.0,
        "s",
        "hover over home before landing (Return)",
        f"{_REF} (RTL_LAND_DELAY)",
    ),
)
"""The timing parameters, defaults of PX4 v1.14+ multicopters."""

DEFAULTS: dict[str, float] = {p.name: p.default for p in PARAMETERS}

FITTED_DEFAULTS: dict[str, float] = {
    "start_delay_s": 1.0,
    "settle_s": 0.5,
    "takeoff_extra_s": 3.5,
    "landing_extra_s": 10.0,
    "speed_ratio": 0.99,
    "corner_accel_m2s2": 3.0,
    "corner_jerk_ms3": 8.0,
    "speed_carry_s": 0.0,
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
    """The flight model of a PX4 multicopter with ``firmware_params`` (firmware units;
    missing ones take their defaults, others are ignored) and the ``fitted`` quantities."""
    fw = dict(DEFAULTS)
    for k, v in (firmware_params or {}).items():
        if k in fw and v is not None:
            fw[k] = float(v)
    fit = dict(FITTED_DEFAULTS)
    fit.update(shipped_fit("px4"))
    for k, v in (fitted or {}).items():
        if k not in fit:
            raise FlightParamsError(f"flight.fitted.{k}: not a fitted quantity of px4")
        fit[k] = float(v)
    values = {
        "accel_ms2": fw["MPC_ACC_HOR"],
        "jerk_ms3": fw["MPC_JERK_AUTO"],
        "radius_m": fw["NAV_ACC_RAD"],
        "speed_ratio": fit["speed_ratio"],
        "start_delay_s": fit["start_delay_s"],
        "settle_s": fit["settle_s"],
        "altitude_m": altitude_m,
        "liftoff_alt_m": 0.5,
        "climb_speed_ms": fw["MPC_Z_V_AUTO_UP"],
        "climb_accel_ms2": fw["MPC_ACC_UP_MAX"],
        "climb_jerk_ms3": fw["MPC_JERK_AUTO"],
        "tko_speed_ms": fw["MPC_TKO_SPEED"],
        "tko_alt_low_m": fw["MPC_LAND_ALT2"],
        "tko_alt_high_m": fw["MPC_LAND_ALT1"],
        "takeoff_extra_s": fit["takeoff_extra_s"],
        "descent_speed_ms": fw["MPC_Z_V_AUTO_DN"],
        "land_speed_ms": fw["MPC_LAND_SPEED"],
        "land_alt_high_m": fw["MPC_LAND_ALT1"],
        "land_alt_low_m": fw["MPC_LAND_ALT2"],
        "landing_extra_s": fit["landing_extra_s"],
        "return_loiter_s": max(fw["RTL_LAND_DELAY"], 0.0),
        "return_speed_ms": fw["MPC_XY_CRUISE"],
        "default_speed_ms": fw["MPC_XY_CRUISE"],
        "hold_from_radius": 1.0,
        "hold_whole_s": 0.0,
        "corner_accel_m2s2": fit["corner_accel_m2s2"],
        "corner_jerk_ms3": fit["corner_jerk_ms3"],
        "speed_carry_s": fit["speed_carry_s"],
    }
    src = {p.name: p.source for p in PARAMETERS}
    src.update(sources or {})
    for k in FITTED_DEFAULTS:
        src.setdefault(k, "fitted to the PX4 SITL trace (uavplan flight fit)")
    return FlightParams("px4", values, fw, src)
