"""A plan against its flight: the plan's arrival at each stop, the flight model's prediction
for the mission flown, and the arrival in the trace (seconds; the plan's clock starts at
departure, the others at lift-off, which is the same instant for a mission that takes off
at once)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uavplan import geo
from uavplan.flight.errors import FlightError
from uavplan.flight.fit import Flight, load_flight, model_for
from uavplan.flight.fit import load_params as load_fit
from uavplan.flight.params import FlightParams
from uavplan.flight.predict import predict
from uavplan.flight.traces import Events
from uavplan.schedule import Plan

MATCH_M = 5.0
"""How close (m) a mission waypoint must be to a plan stop to be taken for it."""


@dataclass(frozen=True)
class StopCheck:
    """One stop: planned, predicted and flown arrival (s), and its deadline (s)."""

    id: str
    deadline_s: float
    planned_s: float
    predicted_s: float
    flown_s: float

    @property
    def met_in_plan(self) -> bool:
        """The plan says the deadline is met."""
        return self.planned_s <= self.deadline_s

    @property
    def met_in_flight(self) -> bool:
        """The flight met the deadline (False if the stop was never reached)."""
        return math.isfinite(self.flown_s) and self.flown_s <= self.deadline_s


@dataclass(frozen=True)
class CheckReport:
    """Every stop of a plan against its flight, the return and the landing."""

    stops: tuple[StopCheck, ...]
    planned_end_s: float
    predicted_home_s: float
    flown_home_s: float
    predicted_landed_s: float
    flown_landed_s: float
    firmware: str


def _stop_positions(plan: Plan) -> dict[str, tuple[float, float]]:
    p = plan.problem
    if p.frame == "wgs84":
        assert p.depot.lat is not None and p.depot.lon is not None
        out = {}
        for w in p.waypoints:
            assert w.lat is not None and w.lon is not None
            out[w.id] = geo.to_local(w.lat, w.lon, p.depot.lat, p.depot.lon)
        return out
    return {w.id: (w.x_m - p.depot.x_m, w.y_m - p.depot.y_m) for w in p.waypoints}


def _arrivals(flight: Flight, events: Events, plan: Plan) -> dict[str, float]:
    """Arrival (s) per plan stop id: the first mission waypoint at the stop's position."""
    pos = _stop_positions(plan)
    by_seq = {e.seq: e for e in events.steps}
    out: dict[str, float] = {}
    for s in flight.steps:
        if s.kind != "waypoint" or s.seq not in by_seq:
            continue
        best = min(pos, key=lambda k: math.hypot(pos[k][0] - s.x_m, pos[k][1] - s.y_m))
        if math.hypot(pos[best][0] - s.x_m, pos[best][1] - s.y_m) <= MATCH_M and best not in out:
            out[best] = by_seq[s.seq].arrive_s
    return out


def check(
    plan: Plan,
    trace: str | Path,
    *,
    mission: str | Path | None = None,
    params: str | Path | None = None,
) -> CheckReport:
    """Compare ``plan`` with the flown ``trace`` (see the module docstring)."""
    flight = load_flight(trace, mission=mission)
    fp: FlightParams = (
        load_fit(params)
        if params is not None
        else model_for(flight.firmware, flight.firmware_params, {})
    )
    if params is not None and fp.firmware != flight.firmware:
        raise FlightError(
            f"--flight-params: fitted for {fp.firmware}, but the trace is of {flight.firmware}"
        )
    pred = predict(flight.steps, fp)
    flown = _arrivals(flight, flight.flown, plan)
    predicted = _arrivals(flight, pred, plan)
    if not flown:
        raise FlightError(f"{Path(trace).name}: no mission waypoint matches a stop of the plan")
    stops = tuple(
        StopCheck(
            s.id,
            s.deadline_s,
            s.arrive_s,
            predicted.get(s.id, math.nan),
            flown.get(s.id, math.nan),
        )
        for s in plan.stops
    )
    return CheckReport(
        stops,
        plan.duration_s,
        pred.home_s,
        flight.flown.home_s,
        pred.landed_s,
        flight.flown.landed_s,
        flight.firmware,
    )


def _f(x: float) -> str:
    return f"{x:9.1f}" if math.isfinite(x) else f"{'-':>9s}"


def format_check(r: CheckReport) -> str:
    """The report as a text table."""
    lines = [
        f"{'stop':24s} {'deadline':>9s} {'planned':>9s} {'predicted':>9s} {'flown':>9s}"
        f" {'flown-plan':>10s} {'model err':>9s}  deadline"
    ]
    for s in r.stops:
        verdict = "met" if s.met_in_flight else "MISSED"
        if s.met_in_plan and not s.met_in_flight:
            verdict += " (plan: met)"
        lines.append(
            f"{s.id:24s} {s.deadline_s:9.1f} {_f(s.planned_s)} {_f(s.predicted_s)} {_f(s.flown_s)}"
            f" {s.flown_s - s.planned_s:+10.1f} {s.predicted_s - s.flown_s:+9.1f}  {verdict}"
        )
    lines.append(
        f"{'home':24s} {'':9s} {_f(r.planned_end_s)} {_f(r.predicted_home_s)} {_f(r.flown_home_s)}"
    )
    lines.append(
        f"{'landed':24s} {'':9s} {'':9s} {_f(r.predicted_landed_s)} {_f(r.flown_landed_s)}"
    )
    errs = [
        abs(s.predicted_s - s.flown_s) / s.flown_s * 100
        for s in r.stops
        if math.isfinite(s.predicted_s) and math.isfinite(s.flown_s) and s.flown_s > 0
    ]
    plan_met = sum(s.met_in_plan for s in r.stops)
    flown_met = sum(s.met_in_flight for s in r.stops)
    lines.append(
        f"deadlines met: plan {plan_met}, flight {flown_met} of {len(r.stops)};"
        f" flight model ({r.firmware}): median |error| {float(np.median(errs)):.2f} %"
        if errs
        else f"deadlines met: plan {plan_met}, flight {flown_met} of {len(r.stops)}"
    )
    return "\n".join(lines)
