"""The schedule evaluator: the one place that turns (order, speeds) into a judged plan.

Semantics (every solver, report and export reads the :class:`Plan` this module builds):

- The drone departs the depot at t = 0 carrying every parcel it is to drop
  (``q_0 = W_d + sum of positive payloads``; the paper's sum also subtracts the pickups,
  but a pickup is not on board at departure). With a start state
  (:class:`uavplan.problem.Start`) it departs the start position instead, at the clock
  ``time_s``, carrying in addition ``carried_kg``, with ``energy_wh`` in the battery; the
  first leg flies from the start position ("start"), the last to the depot, and the plan
  that visits nothing flies straight home. Visiting a waypoint drops
  its parcel (positive ``payload_kg``) or picks one up (negative). A skipped delivery's parcel
  stays on board and comes back; a skipped pickup is never picked up.
- The mass on a leg is the empty mass plus parcels not yet dropped plus parcels already
  picked up: it depends only on the set of waypoints visited so far, and is computed by
  :mod:`uavplan.carried_mass` as one correctly rounded sum, so that it is the same bit for
  bit whatever the order of the visits (the solvers' kernels compute it the same way).
- Leg i -> j at speed v (m/s) over distance l (m) takes ``l / v`` seconds and
  ``P(mass, v) * l / v`` joules. At a waypoint with ``service_s`` the drone hovers that long
  at the mass it arrived with (``hover_power_w(mass) * service_s`` joules), then departs.
- A waypoint is met when the arrival time is at or before its deadline; a skipped waypoint is
  missed. Times are reported on the problem's clock (from ``time_s`` with a start state);
  whether a stop is met is judged as the solvers judge it, as the time since the start
  against the time left to the deadline (``t - t0 <= deadline - t0``), so a deadline
  already passed at the start is a certain miss.
- A leg's speed must be one of the drone's speed levels (v_min to v_max by the step), not
  above the thrust-limited ``max_speed_ms`` at the leg's mass, and the leg's mass must not
  exceed the maximum take-off mass. Feasible = every leg's speed allowed and total energy
  <= the energy budget (charge at departure, or the start state's ``energy_wh``, minus the
  reserve).
- Objective, in order: fewest missed deadlines, then fewest skipped waypoints, then least
  energy (:attr:`Plan.objective`).

Under ``flight`` timing (``problem.timing``, the autopilot in ``problem.flight``) times and
energies are those of the flight model (:mod:`uavplan.flight`) for the mission
``uavplan export`` writes, the clock starting at lift-off:

- the first leg departs when the take-off climb to ``flight.altitude_m`` ends
  (:func:`uavplan.flight.phases.takeoff_s`); its energy includes the climb
  (:func:`uavplan.flight.energy.takeoff_energy_j`, at the take-off mass); with a start
  state the drone is already at altitude, holding its position: no take-off, and the first
  leg departs at the start from rest, as every leg does;
- a leg of ``l`` m at ``v`` m/s arrives (the deadline check) ``arrival_s(l, v)`` after its
  departure, comes to rest and settles ``leg_s(l, v)`` after it, and takes
  ``leg_energy_j(m, l, v)`` at its mass ``m``;
- a stop then hovers ``flight.hover_s(service_s)`` = ``max(service_s, min_hold_s)`` (rounded
  up to whole seconds on ArduPilot) at the mass after its release
  (``stop_energy_j``), and the next leg departs;
- the return leg ends with the landing at the depot (``landing_s``, ``landing_energy_j`` in
  the return leg's ``hover_energy_wh``); ``duration_s`` is the disarm time.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from numbers import Integral
from typing import Any

import numpy as np

from uavplan.carried_mass import mass_add, mass_after, mass_begin, mass_value, new_accumulator
from uavplan.errors import PlanError
from uavplan.flight import energy as flight_energy
from uavplan.flight import phases
from uavplan.power.kernel import max_speed_at, power_at
from uavplan.problem import Problem
from uavplan.tolerances import ENERGY_TOL_WH, MASS_TOL_KG, SPEED_TOL_MS

SPEED_LIMIT_MS = 1e6
"""Speeds above this (m/s), always outside the drone's range, are judged at this speed, so
that every figure of the plan stays finite."""


@dataclass(frozen=True)
class Leg:
    """One flight between two stops ("depot" for the depot, "start" for a start state's
    position). Units: m, m/s, s (on the problem's clock), kg, Wh."""

    from_id: str
    to_id: str
    distance_m: float
    speed_ms: float
    depart_s: float
    arrive_s: float
    mass_kg: float
    power_w: float
    energy_wh: float
    hover_energy_wh: float
    """Hover energy (Wh) spent at the destination for its service time."""

    def to_dict(self) -> dict[str, Any]:
        """JSON form: ``from``, ``to``, ``distance_m``, ``speed_ms``, ... (SI units)."""
        return {
            "from": self.from_id,
            "to": self.to_id,
            "distance_m": self.distance_m,
            "speed_ms": self.speed_ms,
            "depart_s": self.depart_s,
            "arrive_s": self.arrive_s,
            "mass_kg": self.mass_kg,
            "power_w": self.power_w,
            "energy_wh": self.energy_wh,
            "hover_energy_wh": self.hover_energy_wh,
        }


@dataclass(frozen=True)
class Stop:
    """A visited waypoint: arrival (s) against its deadline (s), and the mass change (kg)."""

    id: str
    app: str
    arrive_s: float
    deadline_s: float
    met: bool
    payload_kg: float
    service_s: float

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {
            "id": self.id,
            "app": self.app,
            "arrive_s": self.arrive_s,
            "deadline_s": self.deadline_s,
            "met": self.met,
            "payload_kg": self.payload_kg,
            "service_s": self.service_s,
        }


@dataclass(frozen=True)
class Plan:
    """A judged plan: legs, stops and figures as computed by :func:`evaluate`.

    ``order`` lists the visited waypoint ids in flight order; ``speeds_ms`` has one speed per
    leg, the return leg last. ``optimal`` is True only when a solver proved it.
    ``duration_s`` is the flight time from the start to landing (s); legs and stops give
    times on the problem's clock, which begins at the start state's ``time_s`` (else 0).
    """

    problem: Problem = field(repr=False)
    order: tuple[str, ...]
    speeds_ms: tuple[float, ...]
    legs: tuple[Leg, ...]
    stops: tuple[Stop, ...]
    skipped: tuple[str, ...]
    met: int
    missed: int
    energy_wh: float
    duration_s: float
    feasible: bool
    violations: tuple[str, ...]
    apps: dict[str, dict[str, int]]
    method: str = "evaluate"
    optimal: bool = False
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def energy_budget_wh(self) -> float:
        """The budget (Wh) the plan had: energy at the start minus the reserve."""
        return self.problem.energy_budget_wh

    @property
    def remaining_wh(self) -> float:
        """Battery energy (Wh) left on landing: energy at the start (capacity x initial
        charge, or the start state's ``energy_wh``) - energy used."""
        return self.problem.start_energy_wh - self.energy_wh

    @property
    def objective(self) -> tuple[int, int, float]:
        """Lexicographic key, smaller is better: (missed, skipped, energy_wh)."""
        return (self.missed, len(self.skipped), self.energy_wh)

    def to_dict(self) -> dict[str, Any]:
        """The plan as the JSON document ``uavplan plan --json`` prints (schema in
        docs/problem-and-plan.md): ``timing`` names the mode that judged it, and under flight
        timing ``flight`` the autopilot, altitude, least hold and every quantity of the model
        (so that ``uavplan export`` judges it again the same way)."""
        d = self.problem.drone
        doc: dict[str, Any] = {
            "problem": self.problem.name,
            "method": self.method,
            "optimal": self.optimal,
            "feasible": self.feasible,
            "met": self.met,
            "missed": self.missed,
            "skipped": list(self.skipped),
            "order": list(self.order),
            "energy_wh": self.energy_wh,
            "energy_budget_wh": self.energy_budget_wh,
            "remaining_wh": self.remaining_wh,
            "duration_s": self.duration_s,
            "violations": list(self.violations),
            "legs": [leg.to_dict() for leg in self.legs],
            "stops": [s.to_dict() for s in self.stops],
            "apps": self.apps,
            "stats": self.stats,
            "drone": {
                "profile": d.profile,
                "empty_mass_kg": d.empty_mass_kg,
                "max_takeoff_mass_kg": d.max_takeoff_mass_kg,
                "takeoff_mass_kg": self.problem.takeoff_mass_kg,
                "battery_wh": d.battery_wh,
                "initial_charge": d.initial_charge,
                "reserve_wh": d.reserve_wh,
                "energy_budget_wh": self.energy_budget_wh,
                "speeds_ms": [float(v) for v in d.speed_levels_ms],
            },
        }
        doc["timing"] = self.problem.timing
        if self.problem.timing == "flight" and self.problem.flight is not None:
            doc["flight"] = self.problem.flight.describe()
        if self.problem.start is not None:
            doc["start"] = self.problem.to_dict()["start"]
        return doc


def evaluate(
    problem: Problem,
    order: Sequence[int] | Sequence[str],
    speeds_ms: Sequence[float],
    *,
    method: str = "evaluate",
    optimal: bool = False,
    stats: dict[str, Any] | None = None,
) -> Plan:
    """Judge visiting ``order`` at ``speeds_ms``: times, masses, energies, misses.

    Parameters
    ----------
    problem: the problem.
    order: visited waypoints in flight order, as 0-based indices into ``problem.waypoints``
        or as ids. Waypoints not listed are skipped.
    speeds_ms: one speed (m/s) per leg, ``len(order) + 1`` of them (the return leg last).

    Raises :class:`~uavplan.errors.PlanError` (a ``ValueError``) for an order that repeats
    or names unknown waypoints, an index that is not an integer (floats and bools are not),
    or a wrong number of speeds; an order that breaks energy or speed limits, or flies a
    speed that is not one of the levels, is judged infeasible, with the reasons in
    :attr:`Plan.violations`.
    """
    wps = problem.waypoints
    index = {w.id: i for i, w in enumerate(wps)}
    idx: list[int] = []
    for k, o in enumerate(order):
        if isinstance(o, str):
            if o not in index:
                raise PlanError(f"order: unknown waypoint id {o!r}")
            idx.append(index[o])
        elif isinstance(o, Integral) and not isinstance(o, bool | np.bool_):
            i = int(o)
            if not 0 <= i < len(wps):
                raise PlanError(f"order: waypoint index {i} out of range")
            idx.append(i)
        else:
            raise PlanError(f"order[{k}]: must be a waypoint id or an integer index, got {o!r}")
    if len(set(idx)) != len(idx):
        raise PlanError("order: a waypoint appears twice")
    if len(speeds_ms) != len(idx) + 1:
        raise PlanError(
            f"speeds_ms: need {len(idx) + 1} speeds (one per leg), got {len(speeds_ms)}"
        )

    d = problem.drone
    kind, params = d.power.kind, d.power.params
    levels = d.speed_levels_ms
    dist = problem.leg_distances_m  # row 0: from the start position; column 0: to the depot
    acc = new_accumulator()
    n_terms = mass_begin(acc, problem.takeoff_mass_kg)
    mass = mass_value(acc, n_terms)
    t0 = problem.start_time_s
    t = 0.0  # time since the start (s); reported on the problem's clock as t0 + t
    energy = 0.0
    spec = problem.flight if problem.timing == "flight" else None
    fp = spec.params.packed() if spec is not None else None
    if spec is not None and fp is not None and problem.start is None:
        t = phases.takeoff_s(fp, spec.altitude_m)
        climb_wh = flight_energy.takeoff_energy_j(fp, kind, params, mass, spec.altitude_m) / 3600
    else:  # cruise timing, or a start state: already in the air, no take-off
        climb_wh = 0.0
    legs: list[Leg] = []
    stops: list[Stop] = []
    violations: list[str] = []
    prev = 0  # matrix index: 0 the start (the depot without a start state), i + 1 waypoint i
    prev_id = "depot" if problem.start is None else "start"
    nodes = [*idx, -1]
    for pos, i in enumerate(nodes):
        node = i + 1 if i >= 0 else 0
        to_id = wps[i].id if i >= 0 else "depot"
        v = float(speeds_ms[pos])
        length = float(dist[prev, node])
        vmax = float(max_speed_at(kind, params, mass))
        if not np.isfinite(v) or v <= 0:
            violations.append(f"leg {prev_id}->{to_id}: speed {v!r} m/s is not positive")
            v = max(d.v_min_ms, 1e-3) if not np.isfinite(v) or v <= 0 else v
        if v < d.v_min_ms - SPEED_TOL_MS or v > d.v_max_ms + SPEED_TOL_MS:
            violations.append(
                f"leg {prev_id}->{to_id}: speed {v:g} m/s outside [{d.v_min_ms:g}, {d.v_max_ms:g}]"
            )
            v = min(v, SPEED_LIMIT_MS)  # an absurd speed is judged at a finite one
        elif not np.any(np.abs(levels - v) <= SPEED_TOL_MS):
            violations.append(
                f"leg {prev_id}->{to_id}: speed {v:g} m/s is not one of the speed levels"
                f" ({d.v_min_ms:g} to {d.v_max_ms:g} m/s by {d.speed_step_ms:g})"
            )
        if v > vmax + SPEED_TOL_MS:
            violations.append(
                f"leg {prev_id}->{to_id}: speed {v:g} m/s above the thrust limit {vmax:.2f} m/s"
                f" at {mass:.3f} kg"
            )
        if mass > d.max_takeoff_mass_kg + MASS_TOL_KG:
            violations.append(
                f"leg {prev_id}->{to_id}: mass {mass:.3f} kg above the maximum take-off mass"
            )
        depart = t
        ready = t
        if spec is None or fp is None:
            pw = float(power_at(kind, params, mass, v))
            e_leg = pw * length / v / 3600.0
            t = t + length / v
        else:
            e_leg = flight_energy.leg_energy_j(fp, kind, params, mass, length, v) / 3600.0
            if pos == 0:
                e_leg = e_leg + climb_wh
            ready = depart + phases.leg_s(fp, length, v)
            t = depart + phases.arrival_s(fp, length, v)
            pw = e_leg * 3600.0 / (ready - depart) if ready > depart else 0.0
        energy = energy + e_leg
        e_hover = 0.0
        if i >= 0:
            w = wps[i]
            met = t <= w.deadline_s - t0
            stops.append(Stop(w.id, w.app, t0 + t, w.deadline_s, met, w.payload_kg, w.service_s))
            if spec is not None and fp is not None:
                hold = spec.hover_s(w.service_s)
                after = mass_after(acc, n_terms, -w.payload_kg, new_accumulator())
                e_hover = flight_energy.stop_energy_j(fp, kind, params, after, hold) / 3600.0
                energy = energy + e_hover
            elif w.service_s > 0:
                e_hover = float(power_at(kind, params, mass, 0.0)) * w.service_s / 3600.0
                energy = energy + e_hover
        elif spec is not None and fp is not None:
            alt = spec.altitude_m
            e_hover = flight_energy.landing_energy_j(fp, kind, params, mass, alt, 0.0) / 3600.0
            energy = energy + e_hover
        legs.append(Leg(prev_id, to_id, length, v, t0 + depart, t0 + t, mass, pw, e_leg, e_hover))
        if spec is not None and fp is not None:
            if i >= 0:
                t = ready + spec.hover_s(wps[i].service_s)
            else:
                t = ready + phases.landing_s(fp, spec.altitude_m, 0.0)
        elif i >= 0:
            t = t + wps[i].service_s
        if i >= 0:
            n_terms = mass_add(acc, n_terms, -wps[i].payload_kg)
            mass = mass_value(acc, n_terms)
        prev, prev_id = node, to_id

    budget = problem.energy_budget_wh
    if energy > budget + ENERGY_TOL_WH:
        violations.append(f"energy {energy:.4f} Wh exceeds the budget {budget:.4f} Wh")
    visited = set(idx)
    skipped = tuple(w.id for i, w in enumerate(wps) if i not in visited)
    met_count = sum(1 for s in stops if s.met)
    apps: dict[str, dict[str, int]] = {a: {"met": 0, "missed": 0} for a in problem.apps}
    met_ids = {s.id for s in stops if s.met}
    for w in wps:
        apps[w.app]["met" if w.id in met_ids else "missed"] += 1
    return Plan(
        problem=problem,
        order=tuple(wps[i].id for i in idx),
        speeds_ms=tuple(float(v) for v in speeds_ms),
        legs=tuple(legs),
        stops=tuple(stops),
        skipped=skipped,
        met=met_count,
        missed=len(wps) - met_count,
        energy_wh=energy,
        duration_s=t,
        feasible=not violations,
        violations=tuple(violations),
        apps=apps,
        method=method,
        optimal=optimal,
        stats=dict(stats or {}),
    )
