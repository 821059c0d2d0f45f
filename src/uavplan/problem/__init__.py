"""The planning problem: depot, waypoints and drone, immutable and validated, in SI units.

A :class:`Problem` is built once from validated data and never changes; variants come from
:meth:`Problem.replace`. Positions are held in a local East-North frame (metres) about the
depot; problems given in WGS84 keep the depot's latitude and longitude to map back.

A problem may carry a :class:`Start` state: the plan then begins in flight (a replan) at a
position other than the depot, at a clock time, with parcels and energy on board, instead of
departing the depot at t = 0 with a charged battery.

The package holds the model (:mod:`.model`: the frozen dataclasses and the JSON they write),
the checks of a built problem (:mod:`.checks`), the reader of problem files (:mod:`.reader`)
and the limits the numbers are held to (:mod:`.limits`); every name is importable from here.
"""

from __future__ import annotations

from uavplan.errors import ProblemError  # also importable from here, its former home
from uavplan.problem.checks import direct_return, validate
from uavplan.problem.limits import COORD_LIMIT_M, MAX_SPEED_LEVELS, NUMBER_LIMIT, OFFSET_LIMIT_M
from uavplan.problem.model import Depot, Drone, Problem, Start, Waypoint
from uavplan.problem.reader import (
    load_problem,
    problem_from_dict,
    resolve_drone,
    waypoints_from_rows,
)

__all__ = [
    "COORD_LIMIT_M",
    "MAX_SPEED_LEVELS",
    "NUMBER_LIMIT",
    "OFFSET_LIMIT_M",
    "Depot",
    "Drone",
    "Problem",
    "ProblemError",
    "Start",
    "Waypoint",
    "direct_return",
    "load_problem",
    "problem_from_dict",
    "resolve_drone",
    "validate",
    "waypoints_from_rows",
]
