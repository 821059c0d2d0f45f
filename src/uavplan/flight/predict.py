"""Predicting a mission's events with the flight model: take-off, each arrival and
departure, home, landing (seconds from lift-off), and comparing them with a flown trace.

Stop-to-stop legs use exactly the compiled phase formulas the schedule evaluator uses
(:mod:`uavplan.flight.phases`). Legs through a waypoint without a stop (a corner) are timed
with the same jerk-limited ramps between the speeds at their ends: the vehicle passes a
corner of turn angle ``theta`` at ``min(v_in, v_out, sqrt(C / (1 / sin(phi) - 1)))``, where
``phi = (pi - theta) / 2`` is half the interior angle and ``C`` (``corner_accel_m2s2``) the
fitted lateral acceleration times the distance by which the path may cut the corner; each
speed change costs ``T(dv) * dv / (2 v)`` seconds over cruising at ``v``, with the fitted
``corner_jerk_ms3`` for the ramps into and out of a corner (the firmware blends the corner,
so they are quicker than the ramps from and to rest).

Speeds follow the firmware: a leg flies the last ``DO_CHANGE_SPEED`` before its waypoint
(the firmware default if none); an ArduCopter RTL flies ``RTL_SPEED``, else the speed
commanded by a ``DO_CHANGE_SPEED`` directly before it, else ``WPNAV_SPEED``, then hovers
``RTL_LOIT_TIME``; a PX4 Return flies ``MPC_XY_CRUISE`` and hovers ``RTL_LAND_DELAY``; a
``NAV_LAND`` lands where it is without a hover.

ArduCopter plans the leg to a waypoint while the waypoint before it is still active, at the
speed then in effect; a ``DO_CHANGE_SPEED`` between two waypoints takes hold only
``speed_carry_s`` (fitted) after the new leg starts (:func:`carried_transit_s`). A loiter
between them (the release-then-hover missions ``uavplan export`` writes) avoids this: the
leg after a loiter is planned at the new speed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uavplan.flight import phases
from uavplan.flight.missions import Step
from uavplan.flight.params import FlightParams
from uavplan.flight.profile import ramp_time_s, time_to_go_s
from uavplan.flight.traces import SAME_PLACE_M, Events, StopEvent, is_stop

_BISECT = 60


def _ramp_dist(u: float, v: float, a: float, j: float) -> float:
    return 0.5 * (u + v) * ramp_time_s(abs(v - u), a, j)


def transit_s(
    length_m: float,
    u: float,
    v: float,
    w: float,
    a: float,
    j: float,
    radius_m: float,
    j_corner: float | None = None,
) -> tuple[float, float]:
    """(duration, arrival) in seconds of a leg of ``length_m`` (m) entered at ``u``, cruising
    at ``v`` and left at ``w`` (m/s), with jerk-limited speed changes (``a`` m/s^2, jerk
    ``j`` m/s^3 from and to rest, ``j_corner`` at a corner, i.e. a nonzero end speed); the
    arrival is when the vehicle is ``radius_m`` (m) from the end, taken at the exit speed
    (``w`` > 0)."""
    lo = max(u, w)
    jc = j if j_corner is None else j_corner
    j_in = jc if u > 0 else j
    j_out = jc if w > 0 else j

    def need(vp: float) -> float:
        return _ramp_dist(u, vp, a, j_in) + _ramp_dist(vp, w, a, j_out)

    vp = v
    if need(v) > length_m:
        hi = v
        for _ in range(_BISECT):
            mid = 0.5 * (lo + hi)
            if need(mid) > length_m:
                hi = mid
            else:
                lo = mid
        vp = max(lo, 1e-6)
    t1 = ramp_time_s(abs(vp - u), a, j_in)
    t2 = ramp_time_s(abs(vp - w), a, j_out)
    cruise = max(length_m - need(vp), 0.0) / vp
    total = t1 + cruise + t2
    if w > 0:
        arrive = total - radius_m / w
    else:
        arrive = total - time_to_go_s(radius_m, vp, a, j)
    return total, max(arrive, 0.0)


def carried_transit_s(
    length_m: float,
    u: float,
    v_prev: float,
    v: float,
    w: float,
    a: float,
    j: float,
    j_corner: float,
    radius_m: float,
    carry_s: float,
) -> tuple[float, float] | None:
    """(duration, arrival) in seconds of a leg that the firmware planned at the previous
    leg's speed ``v_prev`` (m/s) and that takes the new speed ``v`` only ``carry_s`` seconds
    after it starts: entered at ``u``, toward ``v_prev``, then from ``v_prev`` to ``v``, left
    at ``w``. None when the leg is too short for that (then :func:`transit_s` applies)."""
    j_in = j_corner if u > 0 else j
    t_a = ramp_time_s(abs(v_prev - u), a, j_in)
    if carry_s <= t_a:
        return None
    d_a = _ramp_dist(u, v_prev, a, j_in) + v_prev * (carry_s - t_a)
    rest = length_m - d_a
    if rest <= _ramp_dist(v_prev, v, a, j) + _ramp_dist(v, w, a, j_corner if w > 0 else j):
        return None
    dur, arr = transit_s(rest, v_prev, v, w, a, j, radius_m, j_corner)
    return carry_s + dur, carry_s + arr


def corner_speed_ms(
    fp: FlightParams,
    pin: tuple[float, float],
    at: tuple[float, float],
    pout: tuple[float, float],
    v_in: float,
    v_out: float,
) -> float:
    """Speed (m/s) at which a waypoint is passed between two legs (see the module doc)."""
    ax, ay = at[0] - pin[0], at[1] - pin[1]
    bx, by = pout[0] - at[0], pout[1] - at[1]
    na, nb = math.hypot(ax, ay), math.hypot(bx, by)
    limit = math.inf
    if na > 0 and nb > 0:
        cos_t = max(-1.0, min(1.0, (ax * bx + ay * by) / (na * nb)))
        theta = math.acos(cos_t)
        phi = 0.5 * (math.pi - theta)
        cut = 1.0 / max(math.sin(phi), 1e-9) - 1.0
        if cut > 1e-9:
            limit = math.sqrt(fp.values["corner_accel_m2s2"] / cut)
    return min(v_in, v_out, limit)


def _leg_speed(fp: FlightParams, s: Step) -> float:
    return s.speed_ms if s.speed_ms > 0 else fp.values["default_speed_ms"]


def return_speed_ms(fp: FlightParams, s: Step) -> float:
    """Commanded speed (m/s) of the leg to a return (``rtl``) or landing (``land``) step."""
    if s.kind == "land":
        return _leg_speed(fp, s)
    if fp.firmware == "px4":
        return fp.values["return_speed_ms"]
    if fp.values["return_speed_ms"] > 0:
        return fp.values["return_speed_ms"]
    if s.speed_just_before and s.speed_ms > 0:
        return s.speed_ms
    return fp.values["default_speed_ms"]


def predict(steps: Sequence[Step], fp: FlightParams) -> Events:
    """The events of flying ``steps`` with flight model ``fp`` (seconds from lift-off)."""
    p = fp.packed()
    vals = fp.values
    a, j, r = vals["accel_ms2"], vals["jerk_ms3"], vals["radius_m"]
    ratio = vals["speed_ratio"]
    st = list(steps)
    takeoff = phases.takeoff_s(p, st[0].alt_m)
    t = takeoff
    pos = (0.0, 0.0)
    at_rest = True
    entry = 0.0
    out: list[StopEvent] = []
    home = landed = math.nan
    alt = st[0].alt_m
    prev_speed: float | None = None
    for k, s in enumerate(st[1:], start=1):
        here = (s.x_m, s.y_m)
        alt = s.alt_m if s.alt_m > 0 else alt
        length = math.hypot(here[0] - pos[0], here[1] - pos[1])
        if s.kind in ("rtl", "land"):
            v = return_speed_ms(fp, s)
            loiter = vals["return_loiter_s"] if s.kind == "rtl" else 0.0
            if length < SAME_PLACE_M:
                home = ready = t
            else:
                home = t + phases.arrival_s(p, length, v)
                ready = t + phases.leg_s(p, length, v)
            landed = ready + phases.landing_s(p, alt, loiter)
            break
        stop = is_stop(st, k)
        v = _leg_speed(fp, s)
        hold = phases.effective_hold_s(p, s.hold_s)
        carried = (
            vals["speed_carry_s"] > 0
            and st[k - 1].kind == "waypoint"
            and prev_speed is not None
            and abs(prev_speed - v) > 1e-9
        )
        if length < SAME_PLACE_M and s.kind == "loiter":
            # a loiter where the vehicle already is: it hovers the time, nothing else
            arrive = t
            depart = t + hold
            exit_speed = 0.0
        elif (at_rest and stop and not carried) or length < SAME_PLACE_M:
            arrive = t + phases.arrival_s(p, length, v)
            depart = t + phases.leg_s(p, length, v) + hold
            exit_speed = 0.0
        else:
            start = t + (vals["start_delay_s"] if at_rest else 0.0)
            exit_speed = 0.0
            if not stop:
                n = st[k + 1]
                exit_speed = corner_speed_ms(
                    fp, pos, here, (n.x_m, n.y_m), v * ratio, _leg_speed(fp, n) * ratio
                )
            jc = vals["corner_jerk_ms3"]
            timing = None
            if carried:
                assert prev_speed is not None
                timing = carried_transit_s(
                    length,
                    entry,
                    prev_speed * ratio,
                    v * ratio,
                    exit_speed,
                    a,
                    j,
                    jc,
                    r,
                    vals["speed_carry_s"],
                )
            dur, arr = timing or transit_s(length, entry, v * ratio, exit_speed, a, j, r, jc)
            arrive = start + arr
            if not stop:
                depart = start + dur
            elif vals["hold_from_radius"] > 0.5:
                depart = arrive + vals["settle_s"] + hold
            else:
                depart = start + dur + vals["settle_s"] + hold
        out.append(StopEvent(s.seq, s.kind, arrive, depart, stop))
        if s.kind == "waypoint":
            prev_speed = v
        t, pos, at_rest, entry = depart, here, stop, exit_speed
    return Events(takeoff, tuple(out), home, landed)


@dataclass(frozen=True)
class Row:
    """Predicted against flown time (s from lift-off) of one event."""

    event: str
    seq: int
    stop: bool
    predicted_s: float
    flown_s: float

    @property
    def error_s(self) -> float:
        """Predicted minus flown (s)."""
        return self.predicted_s - self.flown_s

    @property
    def error_pct(self) -> float:
        """The error as a percentage of the flown time."""
        return 100.0 * self.error_s / self.flown_s if self.flown_s > 0 else math.nan


def compare(predicted: Events, flown: Events) -> list[Row]:
    """Rows: take-off, each arrival (``arrive``, stops and corners), home, landing."""
    rows = [Row("takeoff", -1, True, predicted.takeoff_s, flown.takeoff_s)]
    for ps, fs in zip(predicted.steps, flown.steps, strict=False):
        if fs.seq != ps.seq:
            break
        if ps.kind == "loiter" and abs(ps.arrive_s - (rows[-1].predicted_s)) < 1e-9:
            continue
        rows.append(Row(f"{ps.kind} {ps.seq}", ps.seq, ps.stop, ps.arrive_s, fs.arrive_s))
    rows.append(Row("home", -1, True, predicted.home_s, flown.home_s))
    rows.append(Row("landed", -1, True, predicted.landed_s, flown.landed_s))
    return [r for r in rows if math.isfinite(r.flown_s) and math.isfinite(r.predicted_s)]


def summary(rows: Sequence[Row]) -> dict[str, float]:
    """Median absolute error (%), worst error (s and %), over the arrivals at stops
    (``arrive_stops``), at corners, and the landing error (s)."""
    stops = [r for r in rows if r.event.split()[0] in ("waypoint", "loiter", "home") and r.stop]
    corners = [r for r in rows if not r.stop]
    land = [r for r in rows if r.event == "landed"]

    def med(rs: Sequence[Row]) -> float:
        return float(np.median([abs(x.error_pct) for x in rs])) if rs else math.nan

    def worst(rs: Sequence[Row]) -> float:
        return max((abs(x.error_s) for x in rs), default=math.nan)

    def worst_pct(rs: Sequence[Row]) -> float:
        return max((abs(x.error_pct) for x in rs), default=math.nan)

    return {
        "stops": float(len(stops)),
        "stop_median_abs_pct": med(stops),
        "stop_worst_s": worst(stops),
        "stop_worst_pct": worst_pct(stops),
        "corners": float(len(corners)),
        "corner_median_abs_pct": med(corners),
        "corner_worst_s": worst(corners),
        "corner_worst_pct": worst_pct(corners),
        "landing_error_s": land[0].error_s if land else math.nan,
    }
