"""Every error uavplan raises on purpose, and the one helper for optional dependencies.

All derive from :class:`UavplanError`. Its message is one line that starts with the field,
option or file at fault, then the problem (``"waypoints[2].deadline_s: must be >= 0 seconds,
got -1"``); the command line prints it as ``error: <message>`` and exits with status 2. Any
other exception escaping a command is a bug.

=========================  ================================================================
class                      raised for
=========================  ================================================================
``ProblemError``           problem data that cannot be planned (:mod:`uavplan.problem`)
``ProfileError``           a drone profile that cannot be found or read, bad input to
                           ``uavplan power``
``FitError``               traces or logs a power model cannot be fitted to
``FormatError``            a mission file or an export request that cannot be honoured
``PlanError``              an order or speeds the evaluator cannot judge (unknown or
                           repeated waypoints, wrong number of speeds)
``OptionError``            a bad command-line option or solver argument
``OutputError``            a document that cannot be written (a non-finite number in it)
``MissingDependencyError`` an optional package that is not installed (names the extra)
``SolverError``            a solver result the evaluator does not confirm (a bug)
``BenchError``             a benchmark run or report that cannot go on
=========================  ================================================================

The input errors also derive from :class:`ValueError`, and ``SolverError`` and ``BenchError``
from :class:`RuntimeError`, as they did before there was one base.
"""

from __future__ import annotations

import importlib
from types import ModuleType


class UavplanError(Exception):
    """Base of every error uavplan raises on purpose: one line, field first."""


class ProblemError(UavplanError, ValueError):
    """Invalid problem data. The message is one line that names the field and the problem."""


class ProfileError(UavplanError, ValueError):
    """A drone profile that cannot be found or read; the message names the field."""


class FitError(UavplanError, ValueError):
    """Input a power model cannot be fitted to; the message names the file or field."""


class FormatError(UavplanError, ValueError):
    """A mission file or export request that cannot be honoured: one line, naming the cause."""


class PlanError(UavplanError, ValueError):
    """An order or a list of speeds the evaluator cannot judge (names ``order`` or
    ``speeds_ms``). Orders that break limits are judged infeasible instead."""


class OptionError(UavplanError, ValueError):
    """A bad command-line option or solver argument; the message names the option."""


class OutputError(UavplanError, ValueError):
    """A document that cannot be written as asked, e.g. JSON with a non-finite number."""


class MissingDependencyError(UavplanError, ImportError):
    """An optional package is not installed; the message names the extra that installs it."""


class SolverError(UavplanError, RuntimeError):
    """A solver produced a result the evaluator does not confirm (a bug, never expected)."""


class BenchError(UavplanError, RuntimeError):
    """A benchmark run or report cannot go on: a result the evaluator does not confirm, a
    missing optional package, a malformed results file. The message is one line."""


def require(module: str, extra: str) -> ModuleType:
    """Import an optional dependency, or raise :class:`MissingDependencyError` naming the
    pip extra that installs it (``module`` may be dotted, e.g. ``"matplotlib.pyplot"``)."""
    try:
        return importlib.import_module(module)
    except ImportError:
        top = module.split(".", 1)[0]
        raise MissingDependencyError(
            f"{top} is not installed; install it with: python3 -m pip install 'uavplan[{extra}]'"
        ) from None


__all__ = [
    "BenchError",
    "FitError",
    "FormatError",
    "MissingDependencyError",
    "OptionError",
    "OutputError",
    "PlanError",
    "ProblemError",
    "ProfileError",
    "SolverError",
    "UavplanError",
    "require",
]
