"""Mission options shared by the QGroundControl, WPL and MAVLink writers, and the WGS84
positions of a plan's depot and stops.

Local-frame problems (``x_m``/``y_m``) have no latitude or longitude: a mission file for one
needs an origin (the depot's WGS84 position, ``--origin LAT,LON``); without it the writers
refuse with a :class:`~uavplan.formats.FormatError`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from uavplan import geo
from uavplan.formats import FormatError
from uavplan.schedule import Plan

RELEASES = ("gripper", "winch", "servo", "none")
"""Payload-release actions: DO_GRIPPER release, DO_WINCH deliver, DO_SET_SERVO, or nothing."""
FIRMWARES = {"px4": 12, "ardupilot": 3}
"""Firmware name -> MAV_AUTOPILOT number (QGroundControl's ``firmwareType``)."""
VEHICLES = {
    "quadrotor": 2,
    "coaxial": 3,
    "helicopter": 4,
    "hexarotor": 13,
    "octorotor": 14,
    "tricopter": 15,
}
"""Vehicle name -> MAV_TYPE number (QGroundControl's ``vehicleType``)."""


@dataclass(frozen=True)
class MissionOptions:
    """How a plan becomes a flyable mission.

    Attributes
    ----------
    altitude_m: cruise altitude above home (metres), for take-off and every waypoint.
    min_hold_s: least hover (seconds) at each stop, so the parcel is released in a hover;
        the hold is ``max(service_s, min_hold_s)``.
    release: payload-release action at each delivery: ``gripper`` (DO_GRIPPER release),
        ``winch`` (DO_WINCH deliver), ``servo`` (DO_SET_SERVO to ``servo_pwm``) or ``none``.
    gripper_id, winch_id: instance numbers of the gripper and the winch (1-based).
    servo_channel, servo_pwm: output channel and PWM (microseconds) for ``servo`` releases.
    firmware: ``px4`` or ``ardupilot`` (QGroundControl's ``firmwareType``; the hover is
        rounded up to whole seconds for ArduPilot, and its item lists start with home), or
        None to take it from the file format (:meth:`for_format`).
    vehicle: MAV_TYPE name (QGroundControl's ``vehicleType``), e.g. ``quadrotor``.
    origin: (lat, lon) degrees of the depot for local-frame problems; ignored for WGS84 ones.
    home_alt_m: altitude of home above mean sea level (metres), for the planned home position.
    acceptance_m: waypoint acceptance radius (metres); 0 lets the autopilot choose.
    """

    altitude_m: float = 30.0
    min_hold_s: float = 2.0
    release: str = "gripper"
    gripper_id: int = 1
    winch_id: int = 1
    servo_channel: int = 9
    servo_pwm: int = 1900
    firmware: str | None = "px4"
    vehicle: str = "quadrotor"
    origin: tuple[float, float] | None = None
    home_alt_m: float = 0.0
    acceptance_m: float = 0.0

    def __post_init__(self) -> None:
        if not 0 < self.altitude_m < 10000:
            raise FormatError(f"--altitude: must be in (0, 10000) m, got {self.altitude_m:g}")
        if not 0 <= self.min_hold_s < 3600:
            raise FormatError(f"--min-hold: must be in [0, 3600) s, got {self.min_hold_s:g}")
        if self.release not in RELEASES:
            raise FormatError(f"--release: unknown {self.release!r} (known: {', '.join(RELEASES)})")
        if self.firmware is not None and self.firmware not in FIRMWARES:
            raise FormatError(
                f"--firmware: unknown {self.firmware!r} (known: {', '.join(FIRMWARES)})"
            )
        if self.vehicle not in VEHICLES:
            raise FormatError(f"--vehicle: unknown {self.vehicle!r} (known: {', '.join(VEHICLES)})")
        if self.origin is not None:
            lat, lon = self.origin
            if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                raise FormatError(f"--origin: not a latitude,longitude in degrees: {lat},{lon}")
        if not -1000 <= self.home_alt_m <= 10000:
            raise FormatError(
                f"--home-alt: must be in [-1000, 10000] m above sea level, got {self.home_alt_m:g}"
            )
        if not 800 <= self.servo_pwm <= 2200:
            raise FormatError(f"--servo-pwm: must be in [800, 2200] us, got {self.servo_pwm}")

    def for_plan(self, plan: Plan, fmt: str) -> MissionOptions:
        """:meth:`for_format`, the firmware defaulting to the one a flight-timed plan was
        judged for; the firmware, ``--min-hold`` and ``--altitude`` of a flight-timed plan
        must be the ones that timed it (a one-line :class:`FormatError` otherwise)."""
        spec = plan.problem.flight if plan.problem.timing == "flight" else None
        opts = self
        if spec is not None and self.firmware is None:
            opts = dataclasses.replace(self, firmware=spec.firmware)
        opts = opts.for_format(fmt)
        if spec is None:
            return opts
        if opts.firmware != spec.firmware:
            raise FormatError(
                f"--firmware {opts.firmware}: the plan was timed for {spec.firmware}'s flight"
                f" model; export it for {spec.firmware} or plan again"
            )
        if abs(opts.min_hold_s - spec.min_hold_s) > 1e-9:
            raise FormatError(
                f"--min-hold: {opts.min_hold_s:g} s, but the plan counted {spec.min_hold_s:g} s"
                " at each stop (flight.min_hold_s)"
            )
        if abs(opts.altitude_m - spec.altitude_m) > 1e-9:
            raise FormatError(
                f"--altitude: {opts.altitude_m:g} m, but the plan was timed at"
                f" {spec.altitude_m:g} m (flight.altitude_m)"
            )
        return opts

    def for_format(self, fmt: str) -> MissionOptions:
        """These options with the firmware the file format ``fmt`` implies when none is
        given: a WPL file is ArduPilot's (item 0 is home), a QGroundControl plan names its
        firmware and defaults to PX4, and a MAVLink item list must say which (ArduPilot's
        starts with home, PX4's with the take-off). Raises :class:`FormatError` for the
        ambiguous and the contradictory cases."""
        fw = self.firmware
        if fmt == "wpl":
            if fw == "px4":
                raise FormatError(
                    "--firmware px4: a WPL file is ArduPilot's mission format (item 0 is home,"
                    " which PX4 has not); use -f qgc or -f mavlink --firmware px4"
                )
            fw = "ardupilot"
        elif fmt == "mavlink" and fw is None:
            raise FormatError(
                "--firmware: -f mavlink needs px4 or ardupilot (ArduPilot's item list starts"
                " with home at seq 0, PX4's with the take-off)"
            )
        elif fw is None:
            fw = "px4"
        return dataclasses.replace(self, firmware=fw)


def parse_origin(text: str | None) -> tuple[float, float] | None:
    """``"LAT,LON"`` (degrees) -> (lat, lon); None stays None."""
    if text is None:
        return None
    parts = text.split(",")
    try:
        lat, lon = (float(p) for p in parts)
    except ValueError:
        raise FormatError(f"--origin: expected LAT,LON in degrees, got {text!r}") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise FormatError(f"--origin: not a latitude,longitude in degrees: {text!r}")
    return lat, lon


@dataclass(frozen=True)
class Positions:
    """WGS84 positions (degrees) of a plan's depot and waypoints, by waypoint id."""

    depot: tuple[float, float]
    waypoints: dict[str, tuple[float, float]]


def refuse_start_state(plan: Plan, what: str = "this export") -> None:
    """Raise :class:`FormatError` for a plan that begins in flight (a start state): every
    export describes a flight that departs the depot."""
    if plan.problem.start is not None:
        raise FormatError(
            f"problem {plan.problem.name!r} has a start state (the plan begins in flight):"
            f" {what} writes flights that depart the depot only"
        )


def wgs84_positions(
    plan: Plan, origin: tuple[float, float] | None, what: str = "this export"
) -> Positions:
    """The depot and waypoint positions of ``plan`` in WGS84 (lat, lon degrees).

    WGS84 problems keep their own positions; local-frame ones are placed about ``origin``
    (the depot's lat, lon) with :func:`uavplan.geo.to_wgs84`. Raises :class:`FormatError`
    for a local-frame problem without an origin.
    """
    p = plan.problem
    refuse_start_state(plan, what)
    if p.frame == "wgs84":
        assert p.depot.lat is not None and p.depot.lon is not None
        wps: dict[str, tuple[float, float]] = {}
        for w in p.waypoints:
            assert w.lat is not None and w.lon is not None
            wps[w.id] = (w.lat, w.lon)
        return Positions((p.depot.lat, p.depot.lon), wps)
    if origin is None:
        raise FormatError(
            f"problem {p.name!r} is in a local frame (x_m/y_m): {what} needs the depot's"
            " position, give --origin LAT,LON"
        )
    lat0, lon0 = origin
    return Positions(
        origin,
        {
            w.id: geo.to_wgs84(w.x_m - p.depot.x_m, w.y_m - p.depot.y_m, lat0, lon0)
            for w in p.waypoints
        },
    )
