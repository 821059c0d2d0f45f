"""The results of a bench run: the re-check by the schedule evaluator, and the files.

A results document is ``{"meta": ..., "results": [row, ...]}`` (rows as
:func:`uavplan.bench.run.row_of` makes them); ``results.json`` holds it all and
``results.csv`` the table's :data:`COLUMNS`.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from uavplan._files import write_text_atomic
from uavplan.bench import BenchError
from uavplan.jsonio import as_finite, dumps_json, read_json
from uavplan.problem import Problem
from uavplan.schedule import evaluate
from uavplan.tolerances import ENERGY_TOL_WH

COLUMNS: tuple[str, ...] = (
    "instance",
    "n",
    "class",
    "depot",
    "method",
    "met",
    "missed",
    "skipped",
    "energy_wh",
    "feasible",
    "optimal",
    "wall_ms",
)
"""Columns of results.csv (energy in Wh, wall time in ms)."""


def check_rows(rows: Sequence[dict[str, Any]], problems: dict[str, Problem]) -> None:
    """Re-judge every row with the evaluator; raise :class:`BenchError` naming every row
    whose plan is infeasible or whose figures the evaluator does not confirm, and every
    instance where a method beats a plan claimed optimal."""
    bad: list[str] = []
    worst_claim: dict[str, tuple[int, int, float]] = {}
    for row in rows:
        key = f"{row['instance']}/{row['method']}"
        problem = problems.get(row["instance"])
        if problem is None:
            bad.append(f"{key}: unknown instance")
            continue
        try:
            plan = evaluate(problem, row["order"], row["speeds_ms"])
        except ValueError as exc:
            bad.append(f"{key}: {exc}")
            continue
        if not plan.feasible or not row["feasible"]:
            bad.append(f"{key}: infeasible ({'; '.join(plan.violations) or 'claimed'})")
        for field, value in (
            ("met", plan.met),
            ("missed", plan.missed),
            ("skipped", len(plan.skipped)),
            ("n", problem.n),
        ):
            if row[field] != value:
                bad.append(f"{key}: {field} is {row[field]}, the evaluator says {value}")
        if not math.isclose(row["energy_wh"], plan.energy_wh, rel_tol=0, abs_tol=1e-6):
            bad.append(
                f"{key}: energy_wh is {row['energy_wh']}, the evaluator says {plan.energy_wh}"
            )
        if row["optimal"]:  # keep the worst claim: anything better refutes it
            prev = worst_claim.get(row["instance"])
            worst_claim[row["instance"]] = (
                plan.objective if prev is None else max(prev, plan.objective)
            )
        row["_objective"] = plan.objective
    for row in rows:
        opt = worst_claim.get(row["instance"])
        obj = row.pop("_objective", None)
        if opt is not None and obj is not None and _better(obj, opt):
            bad.append(
                f"{row['instance']}/{row['method']}: beats the plan claimed optimal"
                f" ({obj[0]} missed vs {opt[0]})"
            )
    if bad:
        more = f" (and {len(bad) - 5} more)" if len(bad) > 5 else ""
        raise BenchError(f"results re-check failed: {'; '.join(bad[:5])}{more}")


def _better(a: tuple[int, int, float], b: tuple[int, int, float]) -> bool:
    if (a[0], a[1]) != (b[0], b[1]):
        return (a[0], a[1]) < (b[0], b[1])
    return a[2] < b[2] - 1e-6 - ENERGY_TOL_WH


def write_results(doc: dict[str, Any], out: Path) -> tuple[Path, Path]:
    """Write ``results.json`` and ``results.csv`` into ``out``; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    jpath, cpath = out / "results.json", out / "results.csv"
    write_text_atomic(jpath, dumps_json(doc, indent=1) + "\n")
    write_text_atomic(cpath, to_csv(doc["results"]))
    return jpath, cpath


def to_csv(rows: Sequence[dict[str, Any]]) -> str:
    """The results table as CSV text, :data:`COLUMNS` only."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(COLUMNS), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow(r)
    return buf.getvalue()


def read_results(folder: Path) -> dict[str, Any]:
    """The results document of a run folder (``results.json``)."""
    path = folder / "results.json"
    doc = read_json(path, BenchError)
    if not isinstance(doc, dict) or not isinstance(doc.get("results"), list):
        raise BenchError(f"{path}: not a results file (no 'results' list)")
    for i, row in enumerate(doc["results"]):
        _check_row(row, f"{path}: results[{i}]")
    return doc


_ROW_TYPES: dict[str, Callable[[Any], bool]] = {
    "instance": lambda v: isinstance(v, str),
    "method": lambda v: isinstance(v, str),
    "order": lambda v: isinstance(v, list) and all(isinstance(o, str) for o in v),
    "speeds_ms": lambda v: isinstance(v, list) and all(as_finite(s) is not None for s in v),
    "feasible": lambda v: isinstance(v, bool),
    "optimal": lambda v: isinstance(v, bool),
    "met": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "missed": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "skipped": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "n": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "energy_wh": lambda v: as_finite(v) is not None,
}


def _check_row(row: Any, where: str) -> None:
    """Raise :class:`BenchError` unless ``row`` has the fields the re-check reads."""
    if not isinstance(row, dict):
        raise BenchError(f"{where}: must be an object")
    for key, ok in _ROW_TYPES.items():
        if key not in row or not ok(row[key]):
            raise BenchError(f"{where}.{key}: missing or of the wrong type")
