"""How well the flight model predicts flown missions: per flight, the arrival at every stop
and corner, the landing, against the bounds a plan needs.

Bounds (:data:`BOUNDS`): per flight, the median absolute error of the stop arrivals at most
1 %; no stop off by more than 3 % of its flown arrival time or 2 s, whichever is larger; the
landing (disarm) within 5 s. Arrivals at corners (waypoints flown through without a stop) are
reported separately. Times are seconds from lift-off, so an error at a late stop includes
every error before it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from uavplan.flight.fit import Flight, accuracy, fit
from uavplan.flight.predict import Row

MEDIAN_PCT = 1.0
STOP_PCT = 3.0
STOP_S = 2.0
LANDING_S = 5.0
BOUNDS = {
    "median_abs_pct": MEDIAN_PCT,
    "stop_pct": STOP_PCT,
    "stop_s": STOP_S,
    "landing_s": LANDING_S,
}


@dataclass(frozen=True)
class FlightAccuracy:
    """The rows of one flight and their summary against :data:`BOUNDS`."""

    name: str
    firmware: str
    rows: tuple[Row, ...]

    @property
    def stops(self) -> list[Row]:
        """Arrivals at stops (waypoints with a hold, loiters, home)."""
        return [r for r in self.rows if r.stop and r.event not in ("takeoff", "landed")]

    @property
    def corners(self) -> list[Row]:
        """Arrivals at waypoints flown through."""
        return [r for r in self.rows if not r.stop]

    @property
    def landing(self) -> Row | None:
        """The landing (disarm) row."""
        return next((r for r in self.rows if r.event == "landed"), None)

    @property
    def median_abs_pct(self) -> float:
        """Median |error| (%) over the stops."""
        return float(np.median([abs(r.error_pct) for r in self.stops])) if self.stops else 0.0

    @property
    def worst_stop(self) -> Row | None:
        """The stop furthest outside its bound, max(3 %, 2 s), relative to that bound."""
        return max(self.stops, key=lambda r: abs(r.error_s) / stop_bound_s(r.flown_s), default=None)

    @property
    def passes(self) -> bool:
        """Whether the flight meets every bound."""
        w = self.worst_stop
        land = self.landing
        return (
            self.median_abs_pct <= MEDIAN_PCT
            and (w is None or abs(w.error_s) <= stop_bound_s(w.flown_s))
            and (land is None or abs(land.error_s) <= LANDING_S)
        )


def stop_bound_s(flown_s: float) -> float:
    """The allowed error (s) at a stop flown at ``flown_s``: max(3 %, 2 s)."""
    return max(STOP_PCT / 100.0 * flown_s, STOP_S)


def evaluate(
    flights: Sequence[Flight], fitted: Mapping[str, Mapping[str, float]]
) -> list[FlightAccuracy]:
    """Each flight predicted with its own firmware parameters and ``fitted[firmware]``."""
    return [
        FlightAccuracy(f.name, f.firmware, tuple(accuracy(f, fitted[f.firmware]))) for f in flights
    ]


def leave_one_out(flights: Sequence[Flight]) -> list[FlightAccuracy | None]:
    """Each flight predicted with quantities fitted to the *other* flights of its firmware
    (None where it is the only one)."""
    out: list[FlightAccuracy | None] = []
    for f in flights:
        others = [g for g in flights if g.firmware == f.firmware and g.name != f.name]
        if not others:
            out.append(None)
            continue
        res = fit(others)
        out.append(FlightAccuracy(f.name, f.firmware, tuple(accuracy(f, res.fitted))))
    return out


def pooled(accs: Sequence[FlightAccuracy]) -> dict[str, float]:
    """Over all flights: stop count, median |error| (%), worst |error| (s), landing worst (s)."""
    stops = [r for a in accs for r in a.stops]
    lands = [abs(a.landing.error_s) for a in accs if a.landing is not None]
    corners = [r for a in accs for r in a.corners]
    return {
        "stops": float(len(stops)),
        "median_abs_pct": float(np.median([abs(r.error_pct) for r in stops]))
        if stops
        else math.nan,
        "worst_s": max((abs(r.error_s) for r in stops), default=math.nan),
        "worst_pct": max((abs(r.error_pct) for r in stops), default=math.nan),
        "landing_worst_s": max(lands, default=math.nan),
        "corners": float(len(corners)),
        "corner_median_abs_pct": float(np.median([abs(r.error_pct) for r in corners]))
        if corners
        else math.nan,
    }
