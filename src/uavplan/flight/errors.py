"""The one error type of the flight package: bad input, reported as one line naming the file
or field (the command line prints it and exits with status 2)."""

from __future__ import annotations

from uavplan.errors import UavplanError


class FlightError(UavplanError, ValueError):
    """Bad flight-model input: parameters, missions, traces or fits."""
