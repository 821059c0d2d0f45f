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
from dataclasses import dataclass, field, replace
from typing import Any

from uavplan.errors import ProblemError
from uavplan.problem import Problem, problem_from_dict
from uavplan.schedule import Plan, evaluate
from uavplan.service.config import Config
from uavplan.solvers import solve


@dataclass(frozen=True)
class StartState:
    """Where a sortie starts: service time (UTC epoch s), the battery's charge (fraction 0..1)
    and, in flight, the position (lat, lon degrees), the energy left (Wh), the requests whose
    parcels are on board and still to drop (``on_board``, with the payload bay each sits in:
    ``bays``) and the mass (kg) on board that no stop drops (``carried_kg``: a cancelled
    delivery's parcel, pickups already collected).

    A sortie from the depot has ``at_depot`` True: no position, nothing on board.
    """

    time_s: float
    charge: float
    position: tuple[float, float] | None = None
    on_board: tuple[str, ...] = ()
    energy_wh: float | None = None
    carried_kg: float = 0.0
    bays: Mapping[str, str] = field(default_factory=dict)
    ahead: tuple[str, ...] = ()
    """In flight: the other stops of the flying mission not yet reached (pickups, visits);
    like the parcels on board they stay in the plan while the energy allows."""

    @property
    def at_depot(self) -> bool:
        """True when the sortie starts on the ground at the depot."""
        return self.position is None and not self.on_board


class CannotKeepReserve(ProblemError):
    """In flight, the energy left does not take the drone home above the reserve even
    directly: it must fly home now."""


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
    """The planning problem of ``rows`` (journal request rows) starting at ``start``.

    Waypoint ids are request ids, deadlines are seconds after the start (0 when passed). In
    flight the problem has the core's start state: the position, the energy left, the mass on
    board that no stop drops; its clock starts at 0 (the start's ``time_s`` is "now"). Each
    delivery sits in a payload bay of its own: a parcel on board keeps the bay it was loaded
    in (``start.bays``), a new one takes the next free bay.
    """
    spec = config.drone_spec
    drone: dict[str, Any] = {"profile": spec} if isinstance(spec, str) else dict(spec)
    drone["initial_charge"] = min(max(start.charge, 1e-6), 1.0)
    lat, lon = config.depot
    bays = config.autopilot.bays
    taken = set(start.bays.values())
    free = [b.id for b in bays if b.id not in taken]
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
        if bays and float(r["payload_kg"]) > 0:
            if r["id"] in start.bays:
                wp["bay"] = start.bays[r["id"]]  # on board: the bay it was loaded in
            elif k < len(free):
                wp["bay"] = free[k]  # each loaded parcel sits in a bay of its own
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
    if start.position is not None:
        battery_wh = config.drone.battery_wh
        doc["start"] = {
            "lat": start.position[0],
            "lon": start.position[1],
            "time_s": 0.0,
            "carried_kg": max(start.carried_kg, 0.0),
            "energy_wh": min(
                start.energy_wh if start.energy_wh is not None else start.charge * battery_wh,
                battery_wh,
            ),
        }
    return problem_from_dict(doc)


def warm_up(config: Config) -> float:
    """Load (or compile, on a first run) the solver kernels the planner uses, by planning two
    requests beside the depot with the service's drone and method, from the depot and from a
    start state in flight, so that no dispatch waits for a compilation. Returns the seconds
    it took."""
    t0 = time.perf_counter()
    lat, lon = config.depot
    rows = [
        {
            "id": f"warm-{i}",
            "lat": lat + 0.0004 * (i + 1),
            "lon": lon,
            "payload_kg": 0.0,
            "deadline": 600.0,
            "app": "warm-up",
            "service_s": 0.0,
        }
        for i in range(2)
    ]
    method = config.service.method
    for start in (
        StartState(time_s=0.0, charge=1.0),
        StartState(time_s=0.0, charge=1.0, position=(lat, lon), energy_wh=None),
    ):
        problem = build_problem(rows, config, start, name="warm-up")
        solve(problem, method, time_limit_s=60.0, seed=config.service.seed)
        if method == "auto":  # past exact's reach auto runs ils
            solve(problem, "ils", time_limit_s=60.0, seed=config.service.seed)
    return time.perf_counter() - t0


def plan_sortie(
    candidates: Sequence[Mapping[str, Any]], config: Config, start: StartState
) -> SortiePlan:
    """Choose the load (module docstring) and plan it within ``plan_time_limit_s``.

    This is the one function every (re)plan calls. In flight (``start`` not at the depot) the
    requests on board (``start.on_board``) are always in the plan (their parcels are in the
    bays); of the other candidates only pickups and zero-payload visits can join (a new
    delivery's parcel is not on board: it is deferred to a later sortie). A parcel on board
    that the energy left cannot take to its stop stays on board (``carried_kg``) and comes
    back; it is deferred with the reason. A plan of None in flight: nothing left to visit,
    fly home. Raises :class:`CannotKeepReserve` when the energy left cannot keep the reserve
    with what is on board (not even flying straight home).
    """
    t0 = time.perf_counter()
    svc = config.service
    drone = config.drone
    capacity = drone.max_takeoff_mass_kg - drone.empty_mass_kg
    order = sorted(candidates, key=lambda r: (float(r["deadline"]), float(r["created"]), r["id"]))
    in_flight = not start.at_depot
    kept = set(start.on_board) | set(start.ahead)
    forced = [dict(r) for r in order if in_flight and r["id"] in kept]
    if forced:
        try:
            build_problem(forced, config, start)
        except ProblemError as exc:
            raise CannotKeepReserve(str(exc)) from None
    loaded: list[dict[str, Any]] = list(forced)
    deferred: list[tuple[dict[str, Any], str]] = []
    mass = sum(abs(float(r["payload_kg"])) for r in forced) + start.carried_kg
    bays = config.autopilot.bays
    room = len(bays) if bays else 1  # without bays one release drops everything at once
    deliveries = sum(1 for r in forced if float(r["payload_kg"]) > 0)
    for r in order:
        row = dict(r)
        if in_flight and row["id"] in kept:
            continue
        if in_flight and float(row["payload_kg"]) > 0:
            deferred.append(
                (row, "not on board: a delivery made in flight waits for a later sortie")
            )
            continue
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
    forced_ids = {r["id"] for r in forced}
    while loaded:
        problem = build_problem(loaded, config, start)
        remaining = max(svc.plan_time_limit_s - (time.perf_counter() - t0), 0.05)
        plan = solve(problem, svc.method, time_limit_s=remaining, seed=svc.seed)
        if plan.skipped and forced_ids & set(plan.skipped):
            plan = _insert_late(plan, [i for i in plan.skipped if i in forced_ids])
        if not plan.skipped:
            break
        budget = problem.energy_budget_wh
        skipped = set(plan.skipped)
        back = [r for r in loaded if r["id"] in skipped and r["id"] in forced_ids]
        reachable = {i for i in skipped if not _insert_late(plan, [i]).skipped}
        for row in [r for r in loaded if r["id"] in skipped]:
            tail = " (its parcel stays on board and comes back)" if row in back else ""
            if row["id"] in reachable:
                why = "deadline: visiting it on this sortie would make other stops late"
            else:
                why = (
                    f"battery: the energy left ({budget:.1f} Wh above the reserve) does not"
                    " reach it on this sortie"
                )
            deferred.append((row, why + tail))
        loaded = [r for r in loaded if r["id"] not in skipped]
        if back:
            start = replace(
                start,
                on_board=tuple(i for i in start.on_board if i not in skipped),
                carried_kg=start.carried_kg + sum(float(r["payload_kg"]) for r in back),
                bays={k: v for k, v in start.bays.items() if k not in skipped},
            )
        plan = None
    return SortiePlan(
        start=start,
        plan=plan,
        loaded=loaded,
        deferred=deferred,
        latency_ms=(time.perf_counter() - t0) * 1e3,
    )


def _insert_late(plan: Plan, ids: Sequence[str]) -> Plan:
    """``plan`` with each of ``ids`` (skipped by the solver) put back where it costs least,
    late if need be, as long as the plan stays feasible (energy, speeds); an id that fits
    nowhere stays skipped. Judged by :func:`uavplan.schedule.evaluate`: a parcel on board is
    better delivered late than flown back."""
    problem = plan.problem
    levels = [float(v) for v in problem.drone.speed_levels_ms]
    for sid in ids:
        order = list(plan.order)
        speeds = list(plan.speeds_ms)
        best: Plan | None = None
        for k in range(len(order) + 1):
            for v in levels:
                cand = evaluate(
                    problem, [*order[:k], sid, *order[k:]], [*speeds[:k], v, *speeds[k:]]
                )
                if not cand.feasible:
                    continue
                if best is None or (cand.missed, cand.energy_wh) < (best.missed, best.energy_wh):
                    best = cand
        if best is not None:
            plan = best
    return plan
