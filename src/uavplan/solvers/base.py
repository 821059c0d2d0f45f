"""What every solver shares: the problem as kernel arrays, the result check, the registry shape."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any, Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from uavplan.errors import SolverError  # also importable from here, its former home
from uavplan.flight import energy as flight_energy
from uavplan.flight import phases
from uavplan.flight.params import NAMES as FLIGHT_NAMES
from uavplan.problem import Problem
from uavplan.schedule import Plan, evaluate
from uavplan.solvers._kernels.common import KernelProblem
from uavplan.tolerances import KERNEL_AGREE_REL

COMPLETE = "complete"
"""``stats["status"]`` of a heuristic that ran to its end."""
OPTIMAL = "optimal"
"""``stats["status"]`` of a proven optimum."""
TIME_LIMIT = "time_limit"
"""``stats["status"]`` of a run the time limit cut: its plan is the best found so far."""
LABEL_LIMIT = "label_limit"
"""``stats["status"]`` of an exact run stopped by its label (memory) limit."""


def status_of(*, cut: bool) -> str:
    """``stats["status"]`` of a heuristic run: ``time_limit`` if the limit cut it."""
    return TIME_LIMIT if cut else COMPLETE


def arrays(problem: Problem) -> KernelProblem:
    """Flatten a problem into the one :class:`KernelProblem` every kernel takes."""
    wps = problem.waypoints
    d = problem.drone
    zero = np.zeros(1)
    t0 = problem.start_time_s
    return KernelProblem(
        power_kind=int(d.power.kind),
        power_params=np.ascontiguousarray(d.power.params, dtype=np.float64),
        dist_m=np.ascontiguousarray(problem.leg_distances_m, dtype=np.float64),
        payload_kg=np.concatenate([zero, [w.payload_kg for w in wps]]).astype(np.float64),
        deadline_s=np.concatenate([zero, [w.deadline_s - t0 for w in wps]]).astype(np.float64),
        service_s=np.concatenate([zero, [w.service_s for w in wps]]).astype(np.float64),
        levels_ms=np.ascontiguousarray(d.speed_levels_ms, dtype=np.float64),
        max_takeoff_kg=float(d.max_takeoff_mass_kg),
        takeoff_kg=float(problem.takeoff_mass_kg),
        budget_wh=float(problem.energy_budget_wh),
        **_timing_fields(problem),
    )


def _timing_fields(problem: Problem) -> dict[str, Any]:
    """The :class:`KernelProblem` fields of the problem's timing (as the evaluator uses it)."""
    wps = problem.waypoints
    spec = problem.flight if problem.timing == "flight" else None
    if spec is None:
        return {
            "flight": False,
            "flight_params": np.zeros(len(FLIGHT_NAMES)),
            "hold_s": np.concatenate([[0.0], [w.service_s for w in wps]]).astype(np.float64),
            "start_s": 0.0,
            "start_wh": 0.0,
            "altitude_m": 0.0,
        }
    fp = np.array(spec.params.packed(), dtype=np.float64)  # writable: one numba type
    d = problem.drone
    start_s = start_wh = 0.0
    if problem.start is None:  # with a start state the drone is in the air: no take-off
        start_s = float(phases.takeoff_s(fp, spec.altitude_m))
        start_wh = float(
            flight_energy.takeoff_energy_j(
                fp, d.power.kind, d.power.params, problem.takeoff_mass_kg, spec.altitude_m
            )
            / 3600
        )
    return {
        "flight": True,
        "flight_params": fp,
        "hold_s": np.concatenate([[0.0], [spec.hover_s(w.service_s) for w in wps]]).astype(
            np.float64
        ),
        "start_s": start_s,
        "start_wh": start_wh,
        "altitude_m": float(spec.altitude_m),
    }


def plan_from_levels(
    problem: Problem,
    a: KernelProblem,
    order: NDArray[np.int64],
    nv: int,
    lvl: NDArray[np.int64],
    *,
    method: str,
    optimal: bool,
    stats: Mapping[str, object],
    claimed: tuple[int, int, float] | None,
) -> Plan:
    """Evaluate a kernel's result and check the kernel's own figures against the evaluator.

    A result that visits nothing is the flight from the start straight home. The brute and
    exact kernels count it as 0 Wh, which is its energy only without a start state (0 m), so
    with a start state its energy is not compared: it only ever wins when no plan that visits
    something fits, and it always fits (validation: :func:`uavplan.problem.direct_return`;
    every kernel flies it at the level of least energy, or at a level its own energy check
    passed).
    """
    visit = [int(i) for i in order[:nv]]
    speeds = [float(a.levels_ms[int(k)]) for k in lvl[: nv + 1]]
    plan = evaluate(problem, visit, speeds, method=method, optimal=optimal, stats=dict(stats))
    if not plan.feasible:
        raise SolverError(f"{method}: returned an infeasible plan ({'; '.join(plan.violations)})")
    if claimed is not None:
        m, s, e = claimed
        if nv == 0 and problem.start is not None:
            e = plan.energy_wh
        if (m, s) != (plan.missed, len(plan.skipped)) or abs(
            e - plan.energy_wh
        ) > KERNEL_AGREE_REL * max(1.0, e):
            raise SolverError(
                f"{method}: kernel figures (missed {m}, skipped {s}, {e:.12f} Wh) differ from the"
                f" evaluator's ({plan.missed}, {len(plan.skipped)}, {plan.energy_wh:.12f} Wh)"
            )
    return plan


Guarantee = Literal["optimal", "heuristic"]
"""What a solver promises of its plan: a proven optimum over the speed levels (when its limits
do not cut it), or a good plan without proof."""


class Solver(Protocol):
    """A solver module of the :data:`uavplan.solvers.SOLVERS` registry.

    ``solve`` may take more keyword options (``iterations`` for anneal, ``evaluations`` for
    ils, ...); :func:`uavplan.solvers.solve` checks them against its signature.
    """

    name: str
    """The method's name, as the command line and the plan JSON spell it."""
    guarantee: Guarantee
    """What the plan is worth: proven optimal, or heuristic."""
    reference: bool
    """A slow cross-check of the others (the test oracle), which the bench does not run."""

    def supports(self, problem: Problem) -> bool:
        """Whether the solver can handle the problem within reason (size limits)."""
        ...

    def solve(self, problem: Problem, *, time_limit_s: float = ..., seed: int = ...) -> Plan:
        """Solve within ``time_limit_s`` (s) and return an evaluated, feasible plan."""
        ...


def labelled(plan: Plan, method: str, *, optimal: bool, stats: Mapping[str, object]) -> Plan:
    """``plan`` labelled with the method that found it, its proof and its statistics."""
    return replace(plan, method=method, optimal=optimal, stats=dict(stats))
