"""``uavplan bench``: generate the suites, run methods on them, report on a run."""

from __future__ import annotations

import contextlib
import filecmp
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated

import typer

from uavplan.bench import BenchError
from uavplan.cli_options import (
    Firmware,
    Iterations,
    MinHold,
    ResultsFolder,
    Seed,
    TimeLimit,
    Timing,
)
from uavplan.errors import OptionError

bench_app = typer.Typer(
    no_args_is_help=True,
    help="Benchmarks: generate the paper's and the scaling suite, run methods, report.",
)
"""Errors are :class:`~uavplan.errors.UavplanError`; ``uavplan.cli.main`` prints them as
one line with exit status 2."""

MAX_GENERATOR_SEED = 2**63 - 1
"""Largest seed of ``bench generate``."""


@contextlib.contextmanager
def _writing(option: str, folder: Path) -> Iterator[None]:
    """Turn a failed write into one line naming the option and the folder."""
    try:
        yield
    except OSError as exc:
        raise BenchError(f"{option}: cannot write into {folder} ({exc.strerror})") from None


@bench_app.command("generate")
def generate_cmd(
    suite: Annotated[str, typer.Option(help="paper or scaling.")] = "paper",
    out: Annotated[
        Path | None, typer.Option(help="Folder to write; default benchmarks/SUITE.")
    ] = None,
    seed: Annotated[int, typer.Option(help="Generator seed.")] = 2019,
    check: Annotated[
        bool,
        typer.Option("--check", help="Regenerate into a temporary folder and compare with OUT."),
    ] = False,
) -> None:
    """Write a suite as problem JSON files (byte-identical for the same seed)."""
    from uavplan.bench.generate import write_suite

    if suite not in ("paper", "scaling"):
        raise OptionError(f"--suite: unknown {suite!r} (known: paper, scaling)")
    if not 0 <= seed <= MAX_GENERATOR_SEED:
        raise OptionError(f"--seed: must be an integer in [0, {MAX_GENERATOR_SEED}], got {seed}")
    folder = out if out is not None else Path("benchmarks") / suite
    if check:
        with tempfile.TemporaryDirectory() as tmp:
            fresh = write_suite(suite, Path(tmp), seed)
            diff = [
                p.relative_to(tmp)
                for p in [*fresh, Path(tmp) / "suite.json"]
                if not (folder / p.relative_to(tmp)).is_file()
                or not filecmp.cmp(p, folder / p.relative_to(tmp), shallow=False)
            ]
        if diff:
            raise OptionError(
                f"--check: {len(diff)} file(s) in {folder} differ from seed {seed}, e.g. {diff[0]}"
            )
        typer.echo(f"{folder}: {len(fresh)} instances, identical to seed {seed}")
        return
    with _writing("--out", folder):
        paths = write_suite(suite, folder, seed)
    typer.echo(f"wrote {len(paths)} instances and suite.json to {folder}")


@bench_app.command("run")
def run_cmd(
    suite: Annotated[str, typer.Option(help="Suite name under benchmarks/, or a folder.")] = (
        "paper"
    ),
    methods: Annotated[
        str, typer.Option(help="Comma-separated: greedy,anneal,ils,exact,ortools,pyvrp.")
    ] = "greedy,anneal,exact,ortools,pyvrp",
    workers: Annotated[int, typer.Option(help="Parallel worker processes.")] = 2,
    out: Annotated[Path, typer.Option(help="Folder for results.json and results.csv.")] = Path(
        "results"
    ),
    time_limit: TimeLimit = 1.0,
    exact_time_limit: Annotated[
        float | None,
        typer.Option("--exact-time-limit", help="Seconds for exact (default: --time-limit)."),
    ] = None,
    repeats: Annotated[int, typer.Option(help="Runs per method for the latency median.")] = 3,
    seed: Seed = 0,
    iterations: Iterations = 5000,
    timing: Timing = None,
    firmware: Firmware = None,
    min_hold: MinHold = None,
    profile: Annotated[
        str | None, typer.Option(help="Drone profile to use instead of the instances' own.")
    ] = None,
    engine: Annotated[str, typer.Option(help="process (local pool) or dask.")] = "process",
    scheduler: Annotated[
        str | None,
        typer.Option(help="Dask scheduler address (tcp://host:8786); default: a local cluster."),
    ] = None,
    limit: Annotated[int | None, typer.Option(help="Run only the first LIMIT instances.")] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
) -> None:
    """Run methods on every instance of a suite; write results.json and results.csv."""
    from uavplan.bench.run import RunConfig, instance_files, run, suite_dir, write_results
    from uavplan.solvers import check_arguments

    names = {"time_limit_s": "--time-limit", "seed": "--seed", "iterations": "--iterations"}
    check_arguments(time_limit, seed, {"iterations": iterations}, names)
    if exact_time_limit is not None:
        check_arguments(exact_time_limit, seed, None, {"time_limit_s": "--exact-time-limit"})
    if not 1 <= workers <= 1024:
        raise OptionError(f"--workers: must be in [1, 1024], got {workers}")
    if limit is not None and limit < 0:
        raise OptionError(f"--limit: must be >= 0, got {limit}")
    if repeats < 1:
        raise OptionError(f"--repeats: must be >= 1, got {repeats}")
    method_names = [m.strip() for m in methods.split(",") if m.strip()]
    folder = suite_dir(suite)
    files = instance_files(folder)
    if limit is not None:
        files = files[:limit]
    if not files:
        raise OptionError(f"--suite: no problem files in {folder}")
    config = RunConfig(
        time_limit_s=time_limit,
        exact_time_limit_s=exact_time_limit,
        repeats=repeats,
        seed=seed,
        iterations=iterations,
        profile=profile,
        timing=timing,
        firmware=firmware,
        min_hold_s=min_hold,
    )
    doc = run(
        files,
        method_names,
        config,
        workers=workers,
        engine=engine,
        scheduler=scheduler,
        progress=progress,
        suite=folder.name,
    )
    with _writing("--out", out):
        jpath, cpath = write_results(doc, out)
    typer.echo(
        f"{len(doc['results'])} results on {doc['meta']['instances']} instances, all re-checked"
        f" by the evaluator: {jpath}, {cpath}"
    )


@bench_app.command("check")
def check_cmd(
    results: ResultsFolder,
    suite: Annotated[str | None, typer.Option(help="Suite the results came from.")] = None,
) -> None:
    """Re-check a results file against its suite with the schedule evaluator."""
    from uavplan.bench.run import check_rows, load_problems, read_results

    doc = read_results(results)
    problems = load_problems(doc, suite)
    check_rows(doc["results"], problems)
    typer.echo(f"{len(doc['results'])} results confirmed by the evaluator")


@bench_app.command("report")
def report_cmd(
    results: ResultsFolder,
    out: Annotated[
        Path | None, typer.Option(help="Folder for report.md and figures; default RESULTS.")
    ] = None,
) -> None:
    """Write report.md and PNG figures from a results folder."""
    from uavplan.bench.report import write_report

    with _writing("--out", out if out is not None else results):
        path = write_report(results, out if out is not None else results)
    typer.echo(f"wrote {path}")


__all__ = ["BenchError", "bench_app"]
