"""Validation of a built problem: anything that reaches a solver has passed :func:`validate`.

Also the straight flight home from a start state (:func:`direct_return`), which a problem
with a start state must be able to afford, and the checks of names and ids.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from uavplan.bays import BayError, check_bay_refs
from uavplan.errors import ProblemError
from uavplan.flight.spec import TIMINGS
from uavplan.numbers_in import number
from uavplan.numbers_in import show as _show
from uavplan.power.kernel import max_speed_at, power_at
from uavplan.power.profiles import MIN_SPEED_MS
from uavplan.problem.limits import NUMBER_LIMIT, OFFSET_LIMIT_M
from uavplan.tolerances import MASS_TOL_KG, SPEED_TOL_MS

if TYPE_CHECKING:
    from uavplan.problem.model import Problem


def validate(problem: Problem) -> None:
    """Raise :class:`ProblemError` if the problem cannot be planned as given."""
    d = problem.drone
    if not problem.waypoints:
        raise ProblemError("waypoints: the list is empty; give at least one waypoint")
    check_text(problem.name, "name", blank_ok=True)
    seen: set[str] = set()
    for i, w in enumerate(problem.waypoints):
        where = f"waypoints[{i}]"
        check_id(w.id, f"{where}.id")
        if w.id in seen:
            raise ProblemError(f"{where}.id: duplicate id {w.id!r}")
        if w.id == "depot":
            raise ProblemError(f"{where}.id: 'depot' is reserved for the depot")
        if w.id == "start" and problem.start is not None:
            raise ProblemError(f"{where}.id: 'start' is reserved for the start position")
        seen.add(w.id)
        for name in ("x_m", "y_m", "payload_kg", "deadline_s", "service_s"):
            _finite(getattr(w, name), f"{where}.{name}")
        _within_offset(w.x_m, w.y_m, where)
        if w.deadline_s < 0:
            raise ProblemError(f"{where}.deadline_s: must be >= 0 seconds, got {w.deadline_s:g}")
        if w.service_s < 0:
            raise ProblemError(f"{where}.service_s: must be >= 0 seconds, got {w.service_s:g}")
        check_text(w.app, f"{where}.app")
    try:
        check_bay_refs(problem.payload_bays, [(w.id, w.bay) for w in problem.waypoints])
    except BayError as exc:
        raise ProblemError(str(exc)) from None
    if problem.timing not in TIMINGS:
        raise ProblemError(f"timing: unknown {problem.timing!r} (known: {', '.join(TIMINGS)})")
    if problem.timing == "flight" and problem.flight is None:
        raise ProblemError(
            "flight: missing; flight timing needs the autopilot, e.g."
            ' "flight": {"firmware": "ardupilot"}'
        )
    for name in (
        "empty_mass_kg",
        "max_takeoff_mass_kg",
        "battery_wh",
        "initial_charge",
        "reserve_wh",
        "v_min_ms",
        "v_max_ms",
        "speed_step_ms",
    ):
        _finite(getattr(d, name), f"drone.{name}")
    if d.empty_mass_kg <= 0:
        raise ProblemError(f"drone.empty_mass_kg: must be > 0 kg, got {d.empty_mass_kg:g}")
    if d.battery_wh <= 0:
        raise ProblemError(f"drone.battery_wh: must be > 0 Wh, got {d.battery_wh:g}")
    if not 0 < d.initial_charge <= 1:
        raise ProblemError(f"drone.initial_charge: must be in (0, 1], got {d.initial_charge:g}")
    if d.reserve_wh < 0:
        raise ProblemError(f"drone.reserve_wh: must be >= 0 Wh, got {d.reserve_wh:g}")
    if problem.start is not None:
        _validate_start(problem)
    elif d.energy_budget_wh <= 0:
        raise ProblemError(
            "drone.initial_charge: the charge at departure"
            f" ({d.battery_wh * d.initial_charge:.2f} Wh)"
            f" does not exceed the reserve ({d.reserve_wh:.2f} Wh); the drone cannot fly"
        )
    if d.v_min_ms < MIN_SPEED_MS:
        raise ProblemError(f"drone.v_min_ms: must be >= {MIN_SPEED_MS:g} m/s, got {d.v_min_ms:g}")
    if d.v_min_ms > d.v_max_ms:
        raise ProblemError(
            f"drone.v_min_ms: {d.v_min_ms:g} m/s exceeds v_max_ms {d.v_max_ms:g} m/s"
        )
    if d.speed_step_ms <= 0:
        raise ProblemError(f"drone.speed_step_ms: must be > 0 m/s, got {d.speed_step_ms:g}")
    vehicle_max = float(d.power.max_speed_ms(d.empty_mass_kg))
    if d.v_max_ms > vehicle_max + 1e-9:
        raise ProblemError(
            f"drone.v_max_ms: {d.v_max_ms:g} m/s is above what profile {d.profile!r} allows"
            f" ({vehicle_max:.2f} m/s, its thrust-limited maximum)"
        )
    if d.speed_levels_ms.size > 64:
        raise ProblemError("drone.speed_step_ms: more than 64 speed levels; use a coarser step")
    if d.max_takeoff_mass_kg < d.empty_mass_kg:
        raise ProblemError("drone.max_takeoff_mass_kg: is below the empty mass")
    takeoff = problem.takeoff_mass_kg
    carried = problem.start.carried_kg if problem.start is not None else 0.0
    if takeoff > d.max_takeoff_mass_kg + 1e-12:
        field_name = "start.carried_kg" if carried > 0 else "waypoints.payload_kg"
        also = f" + {carried:g} kg carried" if carried > 0 else ""
        raise ProblemError(
            f"{field_name}: take-off mass {takeoff:.3f} kg (empty {d.empty_mass_kg:g} kg +"
            f" parcels{also}) exceeds the maximum take-off mass {d.max_takeoff_mass_kg:g} kg"
        )
    # The lightest the drone can be is with every parcel dropped and no pickup made.
    lightest = takeoff - sum(max(w.payload_kg, 0.0) for w in problem.waypoints)
    if lightest <= 0:
        raise ProblemError(f"waypoints.payload_kg: carried mass would drop to {lightest:g} kg")
    if float(d.power.max_speed_ms(takeoff)) < d.v_min_ms:
        field_name = "start.carried_kg" if carried > 0 else "waypoints.payload_kg"
        raise ProblemError(
            f"{field_name}: at take-off mass {takeoff:.3f} kg the thrust limit allows"
            f" {float(d.power.max_speed_ms(takeoff)):.2f} m/s, below v_min_ms {d.v_min_ms:g}"
        )


def _validate_start(problem: Problem) -> None:
    """The start state's own fields: finite, in range, in the problem's frame."""
    st = problem.start
    assert st is not None
    d = problem.drone
    for name in ("x_m", "y_m", "time_s", "carried_kg", "energy_wh"):
        _finite(getattr(st, name), f"start.{name}")
    _within_offset(st.x_m, st.y_m, "start")
    if problem.frame == "wgs84" and (st.lat is None or st.lon is None):
        raise ProblemError("start.lat: missing (the problem is in WGS84: give lat and lon)")
    if st.time_s < 0:
        raise ProblemError(f"start.time_s: must be >= 0 seconds, got {st.time_s:g}")
    if st.carried_kg < 0:
        raise ProblemError(f"start.carried_kg: must be >= 0 kg, got {st.carried_kg:g}")
    if st.energy_wh <= 0:
        raise ProblemError(f"start.energy_wh: must be > 0 Wh, got {st.energy_wh:g}")
    if st.energy_wh > d.battery_wh + 1e-9:
        raise ProblemError(
            f"start.energy_wh: {st.energy_wh:g} Wh exceeds the battery capacity {d.battery_wh:g} Wh"
        )
    if st.energy_wh <= d.reserve_wh:
        raise ProblemError(
            f"start.energy_wh: {st.energy_wh:.2f} Wh left does not exceed the reserve"
            f" ({d.reserve_wh:.2f} Wh); fly home directly"
        )


def direct_return(problem: Problem) -> tuple[float, float]:
    """The flight from the start of the plan straight to the depot, visiting nothing: the
    speed (m/s) of its leg and its energy (Wh).

    Under cruise timing the level is chosen as the solvers choose a return leg's level
    (least energy per metre among the levels the thrust limit allows, the fastest on a tie)
    and without a start state the flight is 0 m and costs 0 Wh. Under flight timing the
    level is the one of least flight-model leg energy (the fastest on a tie), and the energy
    counts the take-off (without a start state), the leg and the landing. Either way the
    energy is computed with the evaluator's expressions in its order, so the evaluated plan
    that visits nothing costs exactly this.
    """
    d = problem.drone
    kind, params = d.power.kind, d.power.params
    mass = problem.takeoff_mass_kg
    levels = d.speed_levels_ms
    vmax = float(max_speed_at(kind, params, mass))
    top = -1
    if mass <= d.max_takeoff_mass_kg + MASS_TOL_KG:
        for k in range(levels.size):
            if float(levels[k]) <= vmax + SPEED_TOL_MS:
                top = k
    if top < 0:
        return float(levels[0]), math.inf
    length = float(problem.leg_distances_m[0, 0])
    spec = problem.flight if problem.timing == "flight" else None
    if spec is not None:
        return _direct_return_flown(problem, top, length)
    best_k, best_epm = top, math.inf
    for k in range(top, -1, -1):
        v = float(levels[k])
        epm = float(power_at(kind, params, mass, v)) / v
        if epm < best_epm:
            best_epm, best_k = epm, k
    v = float(levels[best_k])
    pw = float(power_at(kind, params, mass, v))
    return v, pw * length / v / 3600.0


def _direct_return_flown(problem: Problem, top: int, length_m: float) -> tuple[float, float]:
    """:func:`direct_return` under flight timing, up to the level ``top``."""
    import numpy as np

    from uavplan.flight import energy as flight_energy

    spec = problem.flight
    assert spec is not None
    d = problem.drone
    kind, params = d.power.kind, d.power.params
    mass = problem.takeoff_mass_kg
    levels = d.speed_levels_ms
    fp = np.array(spec.params.packed(), dtype=np.float64)
    best_k, best_e = top, math.inf
    for k in range(top, -1, -1):
        e = float(flight_energy.leg_energy_j(fp, kind, params, mass, length_m, float(levels[k])))
        if e < best_e:
            best_e, best_k = e, k
    e_leg = best_e / 3600.0
    if problem.start is None:  # the take-off, counted with the first leg as the evaluator does
        e_leg = e_leg + float(
            flight_energy.takeoff_energy_j(fp, kind, params, mass, spec.altitude_m) / 3600
        )
    landing = float(
        flight_energy.landing_energy_j(fp, kind, params, mass, spec.altitude_m, 0.0) / 3600.0
    )
    return float(levels[best_k]), e_leg + landing


def validate_way_home(problem: Problem) -> None:
    """The plan visiting nothing must fit the energy above the reserve, so that it is always
    a feasible fallback: with a start state the direct flight home, under flight timing also
    the take-off and landing."""
    _, e_home = direct_return(problem)
    budget = problem.energy_budget_wh
    if not e_home <= budget:
        if problem.start is None:
            raise ProblemError(
                f"drone.battery_wh: {budget:.2f} Wh above the {problem.drone.reserve_wh:.2f} Wh"
                f" reserve, but the take-off and landing alone need {e_home:.2f} Wh under"
                " flight timing"
            )
        raise ProblemError(
            f"start.energy_wh: {problem.start_energy_wh:.2f} Wh left, but flying straight home"
            f" needs {e_home:.2f} Wh above the {problem.drone.reserve_wh:.2f} Wh reserve;"
            " fly home directly"
        )


def _within_offset(x_m: float, y_m: float, where: str) -> None:
    """A position east and north of the depot (m) within :data:`OFFSET_LIMIT_M`."""
    for name, v in (("x_m", x_m), ("y_m", y_m)):
        if abs(v) > OFFSET_LIMIT_M:
            raise ProblemError(
                f"{where}.{name}: {v:g} m from the depot is beyond the {OFFSET_LIMIT_M:g} m limit"
            )


def _finite(x: float, where: str) -> None:
    number(x, where, ProblemError, limit=NUMBER_LIMIT)


def check_text(x: str, where: str, *, blank_ok: bool = False) -> None:
    """A name that can be printed and written: valid Unicode (no lone surrogates) and, unless
    ``blank_ok``, not empty or only whitespace."""
    if not blank_ok and not x.strip():
        raise ProblemError(f"{where}: must be a non-empty string, got {_show(x)}")
    try:
        x.encode("utf-8")
    except UnicodeEncodeError:
        raise ProblemError(
            f"{where}: {_show(x)} holds a lone surrogate, which is not a character"
        ) from None


def check_id(x: str, where: str) -> None:
    """A waypoint id: a printable name without commas (``--order`` lists ids with commas)."""
    check_text(x, where)
    if "," in x:
        raise ProblemError(f"{where}: {_show(x)} holds a comma, which --order uses between ids")
    if x != x.strip():
        raise ProblemError(f"{where}: {_show(x)} begins or ends with whitespace")
