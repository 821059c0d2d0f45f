"""Shared test helpers: data folders, problem builders and the command-line runner."""

from __future__ import annotations

import io
import json
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uavplan.problem import Problem, problem_from_dict

DATA = Path(__file__).parent / "data"
EXAMPLES = Path(__file__).parent.parent / "src" / "uavplan" / "examples"


def local_problem(waypoints: list[dict[str, Any]], **drone: Any) -> Problem:
    """A local-frame problem with the quad-1kg profile and drone overrides."""
    return problem_from_dict(
        {
            "name": "test",
            "depot": {"x_m": 0.0, "y_m": 0.0},
            "waypoints": waypoints,
            "drone": {"profile": "quad-1kg", **drone},
        }
    )


@dataclass(frozen=True)
class CliRun:
    """What one ``uavplan`` command did: its exit status and what it printed."""

    code: int
    out: str
    err: str

    def json(self) -> Any:
        """The standard output parsed as JSON."""
        return json.loads(self.out)

    @property
    def error_line(self) -> str:
        """The one line printed on standard error (fails unless there is exactly one)."""
        lines = self.err.strip().splitlines()
        assert len(lines) == 1, self.err
        return lines[0]


def run_cli(*args: str | Path) -> CliRun:
    """Run ``uavplan ARGS`` in this process, capturing standard output and error."""
    from uavplan.cli import main

    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main([str(a) for a in args])
    return CliRun(code, out.getvalue(), err.getvalue())
