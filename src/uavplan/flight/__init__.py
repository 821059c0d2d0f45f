"""Flight model: how long each phase of a delivery takes on a real autopilot, and its energy.

- :mod:`~uavplan.flight.profile`: jerk-limited (S-curve) rest-to-rest kinematics;
- :mod:`~uavplan.flight.params`: the model's quantities (SI) and their packed vector;
- :mod:`~uavplan.flight.ardupilot`, :mod:`~uavplan.flight.px4`: each firmware's timing
  parameters (defaults, units, documentation) mapped onto those quantities;
- :mod:`~uavplan.flight.phases`, :mod:`~uavplan.flight.energy`: compiled scalar formulas of
  take-off, leg, stop and landing durations (s) and energies (J);
- :mod:`~uavplan.flight.vector`: the same over numpy arrays.
"""

from __future__ import annotations

from uavplan.flight import ardupilot, px4
from uavplan.flight.params import FlightParams, FlightParamsError

FIRMWARES = ("ardupilot", "px4")


def default_params(firmware: str, altitude_m: float = 30.0) -> FlightParams:
    """The flight model of ``firmware`` with its default parameters and the shipped fits."""
    if firmware == "ardupilot":
        return ardupilot.flight_params(altitude_m=altitude_m)
    if firmware == "px4":
        return px4.flight_params(altitude_m=altitude_m)
    raise FlightParamsError(f"firmware: unknown {firmware!r} (known: {', '.join(FIRMWARES)})")


__all__ = ["FIRMWARES", "FlightParams", "FlightParamsError", "default_params"]
