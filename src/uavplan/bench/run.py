"""The benchmark runner: every method on every instance, in parallel, re-checked.

Each instance is one task: a worker process (of a local process pool, or of a Dask cluster)
loads the problem from its JSON text, warms the compiled kernels once per process, runs every
method ``repeats`` times (one run only when the first takes over ``REPEAT_ABOVE_MS``), and
returns one row per method with the median wall time. The parent re-checks every row with
the schedule evaluator (:func:`uavplan.bench.results.check_rows`) and writes ``results.json``
(rows and run metadata) and ``results.csv`` (the table's columns); this module also
re-exports those results helpers.
"""

from __future__ import annotations

import os
import platform
import statistics
import subprocess
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from uavplan.bench import BenchError, require
from uavplan.bench.baselines import BASELINES
from uavplan.bench.flight_misses import flight_check
from uavplan.bench.results import COLUMNS, check_rows, read_results, to_csv, write_results
from uavplan.errors import ProblemError
from uavplan.flight.planning import judge_repaired, with_timing
from uavplan.jsonio import parse_json, read_json
from uavplan.problem import Problem, problem_from_dict
from uavplan.schedule import Plan
from uavplan.solvers import SOLVERS

SOLVER_METHODS: tuple[str, ...] = tuple(m for m, s in SOLVERS.items() if not s.reference)
"""Our solvers the runner runs: every one of the registry but the reference (brute)."""
METHODS: tuple[str, ...] = (*SOLVER_METHODS, *BASELINES)
"""Methods the runner knows, in the order rows are written: ours, then the baselines."""
REPEAT_ABOVE_MS = 200.0
"""A method whose first run takes longer than this (ms) is not repeated."""
BASELINE_STATS = ("own_feasible", "own_missed", "truncated", "model_feasible", "model_late")
"""Baseline statistics kept in a row: their own constant-speed plan judged by our
evaluator, waypoints dropped to fit the budget, the routing model's own verdicts."""


@dataclass(frozen=True)
class RunConfig:
    """Settings of a run.

    Attributes
    ----------
    time_limit_s: time limit (s) of every method (anneal also stops at ``iterations``).
    exact_time_limit_s: time limit (s) of the exact solver (default: ``time_limit_s``).
    repeats: runs per method per instance for the latency median.
    seed: seed of anneal and PyVRP.
    iterations: annealing iterations (the paper's 5000).
    profile: drone profile to run with instead of the instances' own (None: as written).
    timing, firmware, min_hold_s: ``--timing``, ``--firmware`` and ``--min-hold`` applied to
        every instance (:func:`uavplan.flight.planning.with_timing`; None: as written).
        Under flight timing our solvers plan with the flight model and the baselines'
        plans are judged, and repaired, in flight
        (:func:`uavplan.flight.planning.judge_repaired`); under cruise timing each row
        also holds its ``flight_check`` (:mod:`uavplan.bench.flight_misses`).
    """

    time_limit_s: float = 1.0
    exact_time_limit_s: float | None = None
    repeats: int = 3
    seed: int = 0
    iterations: int = 5000
    profile: str | None = None
    timing: str | None = None
    firmware: str | None = None
    min_hold_s: float | None = None


# ---------------------------------------------------------------------------------------
# Instances


def suite_dir(suite: str | Path) -> Path:
    """The folder of a suite: a path to a folder, or a name under ``./benchmarks``."""
    p = Path(suite)
    q = Path("benchmarks") / str(suite)
    for folder in (p, q):
        try:
            if folder.is_dir():
                return folder
        except OSError:  # a name too long for the file system
            continue
    raise BenchError(f"--suite: no folder {p} or {q} (run `uavplan bench generate` first?)")


def instance_files(folder: Path) -> list[Path]:
    """The problem files of a suite folder, in the manifest's order when there is one."""
    manifest = folder / "suite.json"
    if manifest.is_file():
        names = read_json(manifest, BenchError)
        if not isinstance(names, dict) or not isinstance(names.get("instances"), list):
            raise BenchError(f"{manifest}.instances: missing or not a list of names")
        return [folder / f"{name}.json" for name in names["instances"]]
    return sorted(p for p in folder.rglob("*.json") if p.name != "suite.json")


def _problem(
    text: str, config: RunConfig | Mapping[str, Any], where: str = "problem"
) -> tuple[dict[str, Any], Problem]:
    """The problem JSON ``text`` with the run's profile and timing applied (``config``: the
    run's settings, or their ``meta.config`` form in a results file)."""
    cfg = asdict(config) if isinstance(config, RunConfig) else config
    doc = parse_json(text, where, ProblemError)
    if not isinstance(doc, dict):
        raise ProblemError(f"{where}: must be a JSON object")
    profile = cfg.get("profile")
    if profile is not None:
        doc = {**doc, "drone": profile}
    problem = with_timing(
        problem_from_dict(doc), cfg.get("timing"), cfg.get("firmware"), cfg.get("min_hold_s")
    )
    return doc, problem


def describe(doc: dict[str, Any]) -> dict[str, Any]:
    """Instance, n, class, depot of a generated problem, read from its name and description
    (``n07/M_C3``, ``n050/pickup_M_A2``); unknown parts are empty strings."""
    name = str(doc.get("name", ""))
    tail = name.rsplit("/", maxsplit=1)[-1]
    parts = tail.split("_")
    cls, depot = "", ""
    if len(parts) >= 2 and len(parts[-1]) >= 2:
        cls, depot = parts[-2], parts[-1][0]
    return {
        "instance": name,
        "n": len(doc.get("waypoints", [])),
        "class": cls,
        "depot": depot,
        "variant": parts[0] if len(parts) == 3 else "base",
    }


# ---------------------------------------------------------------------------------------
# One instance, in a worker


_WARM: set[str] = set()


def _solver(method: str) -> Callable[..., Plan]:
    """The method as ``fn(problem, time_limit_s, seed, iterations)``. Our solvers plan under
    the problem's own timing; a baseline (``l / V`` only) solves a flight-timed problem under
    cruise timing and is judged (and repaired) in flight."""
    if method in SOLVER_METHODS:
        from uavplan.solvers import solve

        def ours(problem: Problem, time_limit_s: float, seed: int, iterations: int) -> Plan:
            opts: dict[str, Any] = {"iterations": iterations} if method == "anneal" else {}
            return solve(problem, method, time_limit_s=time_limit_s, seed=seed, **opts)

        return ours
    if method in BASELINES:
        baseline = BASELINES[method]

        def theirs(problem: Problem, time_limit_s: float, seed: int, iterations: int) -> Plan:
            return judge_repaired(
                problem, lambda p: baseline.solve(p, time_limit_s=time_limit_s, seed=seed)
            )

        return theirs
    raise BenchError(f"--methods: unknown {method!r} (known: {', '.join(METHODS)})")


def supports(method: str, problem: Problem) -> bool:
    """Whether ``method`` runs on ``problem``: the solver registry's answer for our solvers
    (exact: n <= 40 under cruise timing, 20 under flight); the baselines take any size."""
    return method not in SOLVERS or SOLVERS[method].supports(problem)


def warm_up(methods: Iterable[str]) -> None:
    """Load or compile every kernel, and import every library, once per process."""
    from uavplan.bench.generate import Spec, instance

    todo = [m for m in methods if m not in _WARM]
    if not todo:
        return
    problem = problem_from_dict(instance(Spec("paper", 6, "M", "A", 1)))
    for m in todo:
        _solver(m)(problem, 0.05, 0, 200)
        if m == "exact":  # what exact runs past 15 waypoints: ils's incumbent, bounded kernel
            from uavplan.solvers import exact, ils

            ils.solve(problem, evaluations=200)
            exact.solve(problem, time_limit_s=0.05, kernel="bounded")
        _WARM.add(m)


def run_instance(text: str, methods: Sequence[str], config: RunConfig) -> list[dict[str, Any]]:
    """Run ``methods`` on the problem JSON ``text``; one result row per method.

    Wall time (ms) is the median over ``config.repeats`` runs after warm-up; the plan kept is
    the first run's (every method but the time-limited baselines is deterministic).
    """
    warm_up(methods)
    doc, problem = _problem(text, config)
    info = describe(doc)
    rows = []
    for method in methods:
        if not supports(method, problem):
            continue
        fn = _solver(method)
        limit = config.time_limit_s
        if method == "exact" and config.exact_time_limit_s is not None:
            limit = config.exact_time_limit_s
        walls: list[float] = []
        plan: Plan | None = None
        for r in range(max(1, config.repeats)):
            t0 = time.perf_counter()
            got = fn(problem, limit, config.seed, config.iterations)
            walls.append((time.perf_counter() - t0) * 1e3)
            plan = got if plan is None else plan
            if r == 0 and walls[0] > REPEAT_ABOVE_MS:
                break
        assert plan is not None
        row = row_of(info, method, plan, statistics.median(walls), len(walls))
        if problem.timing == "cruise":
            row["flight_check"] = flight_check(problem, plan)
        rows.append(row)
    return rows


def row_of(
    info: dict[str, Any], method: str, plan: Plan, wall_ms: float, runs: int
) -> dict[str, Any]:
    """A result row: the table's columns plus what the re-check needs."""
    return {
        **{k: info[k] for k in ("instance", "n", "class", "depot")},
        "method": method,
        "met": plan.met,
        "missed": plan.missed,
        "skipped": len(plan.skipped),
        "energy_wh": round(plan.energy_wh, 9),
        "feasible": plan.feasible,
        "optimal": plan.optimal,
        "wall_ms": round(wall_ms, 4),
        "variant": info["variant"],
        "order": list(plan.order),
        "speeds_ms": [float(v) for v in plan.speeds_ms],
        "energy_budget_wh": round(plan.energy_budget_wh, 9),
        "runs": runs,
        "status": str(plan.stats.get("status", "")),
        "baseline": {k: plan.stats[k] for k in BASELINE_STATS if k in plan.stats},
    }


# ---------------------------------------------------------------------------------------
# The run


def _commit() -> str:
    """The git commit of the working tree (with ``+dirty`` when it has changes), or ``""``."""
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True, timeout=10
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""
    return head + ("+dirty" if dirty else "")


def run(
    files: Sequence[Path],
    methods: Sequence[str],
    config: RunConfig,
    *,
    workers: int = 2,
    engine: str = "process",
    scheduler: str | None = None,
    progress: bool = True,
    suite: str = "",
) -> dict[str, Any]:
    """Run ``methods`` on every problem file; returns the results document (``meta`` and
    ``results``), re-checked. ``engine`` is ``process`` (a local pool of ``workers``
    processes) or ``dask`` (the Dask scheduler at ``scheduler``, or a local cluster of
    ``workers`` processes when None)."""
    for m in methods:
        if m not in METHODS:
            raise BenchError(f"--methods: unknown {m!r} (known: {', '.join(METHODS)})")
    if workers < 1:
        raise BenchError(f"--workers: must be >= 1, got {workers}")
    texts: dict[str, str] = {}
    problems: dict[str, Problem] = {}
    excluded: list[dict[str, str]] = []
    for f in files:
        text = f.read_text(encoding="utf-8")
        try:
            doc, prob = _problem(text, config, str(f))
        except ProblemError as exc:
            if config.profile is None:
                raise BenchError(f"{f}: {exc}") from None
            # another vehicle may not be able to carry an instance (parcels over its maximum
            # take-off mass): leave the instance out and say so in the results
            name = parse_json(text, str(f), BenchError).get("name", str(f))
            excluded.append({"instance": str(name), "reason": str(exc)})
            continue
        texts[str(f)] = text
        problems[describe(doc)["instance"]] = prob
    if excluded and progress:
        print(
            f"{len(excluded)} instance(s) left out: profile {config.profile!r} cannot fly them"
            f" (first: {excluded[0]['instance']}: {excluded[0]['reason']})"
        )
    if not texts:
        raise BenchError(f"--profile: {config.profile!r} cannot fly any instance of the suite")
    for m in methods:
        if m in BASELINES:
            require(BASELINES[m].library, "bench")
    t0 = time.perf_counter()
    if engine == "process":
        rows = _run_pool(list(texts.values()), methods, config, workers, progress)
    elif engine == "dask":
        rows = _run_dask(list(texts.values()), methods, config, workers, scheduler, progress)
    else:
        raise BenchError(f"--engine: unknown {engine!r} (known: process, dask)")
    order = {name: i for i, name in enumerate(problems)}
    rows.sort(key=lambda r: (order[r["instance"]], METHODS.index(r["method"])))
    check_rows(rows, problems)
    meta = {
        "suite": suite,
        "commit": _commit(),
        "created": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "methods": list(methods),
        "config": asdict(config),
        "engine": engine,
        "workers": workers,
        "instances": len(texts),
        "excluded": excluded,
        "elapsed_s": round(time.perf_counter() - t0, 1),
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(),
        },
    }
    return {"meta": meta, "results": rows}


def _bar(progress: bool, total: int) -> Any:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    bar = Progress(
        TextColumn("[bold]bench"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        disable=not progress,
        transient=False,
    )
    return bar


def _run_pool(
    texts: list[str], methods: Sequence[str], config: RunConfig, workers: int, progress: bool
) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    with _bar(progress, len(texts)) as bar:
        task = bar.add_task("instances", total=len(texts))
        if workers == 1:
            for text in texts:
                rows.extend(run_instance(text, methods, config))
                bar.advance(task)
            return rows
        ctx = get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = [pool.submit(run_instance, t, tuple(methods), config) for t in texts]
            for fut in as_completed(futures):
                rows.extend(fut.result())
                bar.advance(task)
    return rows


def _run_dask(
    texts: list[str],
    methods: Sequence[str],
    config: RunConfig,
    workers: int,
    scheduler: str | None,
    progress: bool,
) -> list[dict[str, Any]]:
    distributed = require("dask.distributed", "dask")
    cluster = None
    if scheduler is None:
        cluster = distributed.LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = distributed.Client(cluster)
    else:
        client = distributed.Client(scheduler)
    rows: list[dict[str, Any]] = []
    try:
        futures = client.map(run_instance, texts, methods=tuple(methods), config=config, pure=False)
        with _bar(progress, len(texts)) as bar:
            task = bar.add_task("instances", total=len(texts))
            for fut in distributed.as_completed(futures):
                rows.extend(fut.result())
                bar.advance(task)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return rows


def load_problems(doc: dict[str, Any], suite: str | None = None) -> dict[str, Problem]:
    """The problems a results document was run on, by instance name, from its suite folder
    (``suite``, or the one recorded in the document), with the run's profile applied."""
    folder = suite_dir(suite if suite is not None else str(doc.get("meta", {}).get("suite", "")))
    config = doc.get("meta", {}).get("config", {})
    out: dict[str, Problem] = {}
    for name in dict.fromkeys(str(r["instance"]) for r in doc["results"]):
        path = folder / f"{name}.json"
        if not path.is_file():
            raise BenchError(f"{path}: instance {name!r} of the results is not in the suite")
        out[name] = _problem(path.read_text(encoding="utf-8"), config)[1]
    return out


__all__ = [
    "COLUMNS",
    "METHODS",
    "SOLVER_METHODS",
    "RunConfig",
    "check_rows",
    "describe",
    "instance_files",
    "load_problems",
    "read_results",
    "row_of",
    "run",
    "run_instance",
    "suite_dir",
    "supports",
    "to_csv",
    "warm_up",
    "write_results",
]
