"""The command line's shared options, each defined once (typer ``Annotated`` aliases).

``uavplan plan``, ``evaluate``, ``export`` and ``bench run`` take the same solver and timing
options; they are declared here so that every command spells, explains and defaults them the
same way::

    def plan_cmd(time_limit: TimeLimit = 1.0, seed: Seed = 0, timing: Timing = None): ...
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

TimeLimit = Annotated[
    float, typer.Option("--time-limit", help="Seconds the solver (each method) may use.")
]
"""``--time-limit`` (s)."""
Seed = Annotated[int, typer.Option("--seed", help="Random seed (annealing, PyVRP).")]
"""``--seed``."""
Iterations = Annotated[int, typer.Option("--iterations", help="Annealing iterations.")]
"""``--iterations``."""
PlanIterations = Annotated[
    int | None,
    typer.Option(
        "--iterations",
        help="Annealing iterations (anneal: 5000 by default; auto: an annealing run of this"
        " many gives exact its incumbent, up to n = 15).",
    ),
]
"""``--iterations`` of ``uavplan plan``, where leaving it out lets ``auto`` start from
exact's own incumbent."""
AsJson = Annotated[bool, typer.Option("--json", help="Print the plan as JSON.")]
"""``--json``."""
Timing = Annotated[
    str | None,
    typer.Option(
        "--timing",
        help="cruise (the paper's l / V) or flight (the autopilot's flight model);"
        " default: the problem file's timing.",
        show_default=False,
    ),
]
"""``--timing cruise|flight``."""
Firmware = Annotated[
    str | None,
    typer.Option(
        "--firmware",
        help="Autopilot whose flight model times the plan (ardupilot or px4); default: the"
        " problem's flight.firmware.",
        show_default=False,
    ),
]
"""``--firmware`` of the flight model (``plan``, ``evaluate``, ``bench run``)."""
MinHold = Annotated[
    float | None,
    typer.Option(
        "--min-hold",
        help="Least hover at each stop (s) under flight timing, as the mission holds it;"
        " default: the problem's flight.min_hold_s (2 s).",
        show_default=False,
    ),
]
"""``--min-hold`` (s)."""
Output = Annotated[
    Path | None, typer.Option("-o", "--output", help="Also write the plan JSON here.")
]
"""``-o/--output`` of the plan JSON."""
WriteTo = Annotated[
    Path, typer.Option("-o", "--output", help="File to write (whole, or not at all).")
]
"""``-o/--output`` of a command whose output is a file (a fit, a profile, traces)."""
Png = Annotated[Path | None, typer.Option("--png", help="Also draw a PNG picture here.")]
"""``--png``."""
ResultsFolder = Annotated[Path, typer.Argument(help="A results folder (results.json).")]
"""The results folder of ``bench check`` and ``bench report``."""
