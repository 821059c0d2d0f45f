"""uavplan: payload-mass-aware trajectory planning for multi-user delivery drones.

>>> import uavplan
>>> problem = uavplan.load_problem("examples/campus_deliveries.json")  # doctest: +SKIP
>>> plan = uavplan.solve(problem, method="auto", time_limit_s=1.0)     # doctest: +SKIP
"""

from __future__ import annotations

from uavplan.errors import ProblemError, SolverError, UavplanError
from uavplan.problem import (
    Depot,
    Drone,
    Problem,
    Start,
    Waypoint,
    load_problem,
    problem_from_dict,
)
from uavplan.schedule import Leg, Plan, Stop, evaluate
from uavplan.solvers import METHODS, SOLVERS, solve

__version__ = "0.1.0"

__all__ = [
    "METHODS",
    "SOLVERS",
    "Depot",
    "Drone",
    "Leg",
    "Plan",
    "Problem",
    "ProblemError",
    "SolverError",
    "Start",
    "Stop",
    "UavplanError",
    "Waypoint",
    "__version__",
    "evaluate",
    "load_problem",
    "problem_from_dict",
    "solve",
]
