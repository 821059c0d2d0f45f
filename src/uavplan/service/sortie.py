"""Building one sortie: which waiting requests the drone takes, and the plan that flies them.

The load rule (Algorithm 1, step 4): requests are taken **earliest deadline first** (ties:
oldest first) while

1. the sortie has fewer than ``max_stops`` stops,
2. the parcels' masses together (deliveries and pickups, both counted, since a pickup adds its
   mass once collected) keep the drone at or under its maximum take-off mass, and
3. the problem stays one the drone can fly (thrust limit at the take-off mass).

The chosen set is planned with :func:`uavplan.solve` from the battery charge read from the
vehicle. A request the planner leaves out because the energy does not reach it is unloaded and
the rest planned again without its mass. Everything not loaded is ``deferred`` with the rule
that left it out. Why this rule: urgent parcels go first, the rule is predictable for an
application (it can tell why it waits), and it never asks the solver to plan a load the drone
cannot lift; the solver still chooses the order and every leg's speed.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from uavplan.errors import ProblemError
from uavplan.problem import Problem, problem_from_dict
from uavplan.schedule import Plan
from uavplan.service.config import Config
from uavplan.solvers import solve


@dataclass(frozen=True)
class StartState:
    """Where a sortie starts: position (lat, lon degrees), service time (UTC epoch s), the
    battery's charge (fraction 0..1) and the requests whose parcels are on board.

    A sortie from the depot has ``at_depot`` True and nothing on board. Planning from any other
    start (in flight) needs the core's start state and is not available yet.
    """

    time_s: float
    charge: float
    position: tuple[float, float] | None = None
    on_board: tuple[str, ...] = ()

    @property
    def at_depot(self) -> bool:
        """True when the sortie starts on the ground at the depot."""
        return self.position is None and not self.on_board


class InFlightReplanUnsupported(RuntimeError):
    """Planning from a start other than the depot is not available yet."""


@dataclass
class SortiePlan:
    """The outcome of :func:`plan_sortie`: the plan (None when nothing can fly), the loaded
    requests in problem order, and the deferred ones with their reasons."""

    start: StartState
    plan: Plan | None
    loaded: list[dict[str, Any]]
    deferred: list[tuple[dict[str, Any], str]] = field(default_factory=list)
    latency_ms: float = 0.0

    def predicted_arrivals(self) -> dict[str, float]:
        """Request id -> predicted arrival (UTC epoch s)."""
        if self.plan is None:
            return {}
        return {s.id: self.start.time_s + s.arrive_s for s in self.plan.stops}


def build_problem(
    rows: Sequence[Mapping[str, Any]], config: Config, start: StartState, name: str = "sortie"
) -> Problem:
    """The planning problem of ``rows`` (journal request rows) departing at ``start``.

    Waypoint ids are request ids, deadlines are seconds after departure (0 when passed).
    """
    spec = config.drone_spec
    drone: dict[str, Any] = {"profile": spec} if isinstance(spec, str) else dict(spec)
    drone["initial_charge"] = min(max(start.charge, 1e-6), 1.0)
    lat, lon = config.depot
    bays = config.autopilot.bays
    waypoints: list[dict[str, Any]] = []
    k = 0
    for r in rows:
        wp: dict[str, Any] = {
            "id": r["id"],
            "lat": r["lat"],
            "lon": r["lon"],
            "payload_kg": r["payload_kg"],
            "deadline_s": max(0.0, float(r["deadline"]) - start.time_s),
            "app": r["app"],
            "service_s": r["service_s"],
        }
        if bays and float(r["payload_kg"]) > 0 and k < len(bays):
            wp["bay"] = bays[k].id  # each loaded parcel sits in a bay of its own
            k += 1
        waypoints.append(wp)
    doc: dict[str, Any] = {
        "name": name,
        "depot": {"lat": lat, "lon": lon},
        "waypoints": waypoints,
        "drone": drone,
    }
    if bays:
        doc["payload_bays"] = [b.to_dict() for b in bays]
    return problem_from_dict(doc)


def plan_sortie(
    candidates: Sequence[Mapping[str, Any]], config: Config, start: StartState
) -> SortiePlan:
    """Choose the load (module docstring) and plan it within ``plan_time_limit_s``.

    This is the one function every (re)plan calls. Raises :class:`InFlightReplanUnsupported`
    for a start other than the depot.
    """
    if not start.at_depot:
        raise InFlightReplanUnsupported(
            "replanning from a position in flight needs a start state in the planning core"
        )
    t0 = time.perf_counter()
    svc = config.service
    drone = config.drone
    capacity = drone.max_takeoff_mass_kg - drone.empty_mass_kg
    order = sorted(candidates, key=lambda r: (float(r["deadline"]), float(r["created"]), r["id"]))
    loaded: list[dict[str, Any]] = []
    deferred: list[tuple[dict[str, Any], str]] = []
    mass = 0.0
    bays = config.autopilot.bays
    room = len(bays) if bays else 1  # without bays one release drops everything at once
    deliveries = 0
    for r in order:
        row = dict(r)
        if len(loaded) >= svc.max_stops:
            deferred.append((row, f"sortie full: at most {svc.max_stops} stops per sortie"))
            continue
        if float(row["payload_kg"]) > 0 and deliveries >= room:
            what = f"all {room} payload bays are taken" if bays else "one release mechanism"
            deferred.append((row, f"bays: {what}, each holding one parcel"))
            continue
        m = abs(float(row["payload_kg"]))
        if mass + m > capacity + 1e-12:
            deferred.append(
                (
                    row,
                    f"mtow: loading its {m:g} kg would take the parcels to {mass + m:.3f} kg,"
                    f" above the {capacity:.3f} kg the drone may carry",
                )
            )
            continue
        try:
            build_problem([*loaded, row], config, start)
        except ProblemError as exc:
            deferred.append((row, f"cannot fly with it: {exc}"))
            continue
        loaded.append(row)
        mass += m
        if float(row["payload_kg"]) > 0:
            deliveries += 1
    plan: Plan | None = None
    while loaded:
        problem = build_problem(loaded, config, start)
        remaining = max(svc.plan_time_limit_s - (time.perf_counter() - t0), 0.05)
        plan = solve(problem, svc.method, time_limit_s=remaining, seed=svc.seed)
        if not plan.skipped:
            break
        budget = problem.drone.energy_budget_wh
        skipped = set(plan.skipped)
        for row in [r for r in loaded if r["id"] in skipped]:
            deferred.append(
                (
                    row,
                    f"battery: the energy left ({budget:.1f} Wh above the reserve) does not"
                    " reach it on this sortie",
                )
            )
        loaded = [r for r in loaded if r["id"] not in skipped]
        plan = None
    return SortiePlan(
        start=start,
        plan=plan,
        loaded=loaded,
        deferred=deferred,
        latency_ms=(time.perf_counter() - t0) * 1e3,
    )
