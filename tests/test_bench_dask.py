"""Scale-out: a Dask local cluster of 2 workers yields the same results as the process pool."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest

from uavplan.bench.run import RunConfig, instance_files, run

ROOT = Path(__file__).parent.parent
PAPER = ROOT / "benchmarks" / "paper"
NAMES = ["n05/H_C3", "n07/L_A2", "n09/M_C1"]
VOLATILE = ("wall_ms",)
METHODS = ["greedy", "anneal", "exact"]
CONFIG = RunConfig(time_limit_s=0.5, repeats=1, iterations=800)


def _strip(doc: dict[str, object]) -> str:
    rows = [{k: v for k, v in r.items() if k not in VOLATILE} for r in doc["results"]]  # type: ignore[attr-defined]
    return json.dumps(rows, sort_keys=True)


@pytest.fixture(scope="module")
def scheduler() -> Iterator[str]:
    """The address of one local Dask cluster of 2 worker processes, shared by this module."""
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        yield cluster.scheduler_address


@pytest.mark.slow
def test_dask_local_cluster_same_results(scheduler: str) -> None:
    files = [PAPER / f"{n}.json" for n in NAMES]
    pool = run(files, METHODS, CONFIG, workers=2, progress=False, suite=str(PAPER))
    dask = run(
        files, METHODS, CONFIG, engine="dask", scheduler=scheduler, progress=False, suite=str(PAPER)
    )
    assert _strip(pool) == _strip(dask)
    assert dask["meta"]["engine"] == "dask"  # type: ignore[index]


@pytest.mark.slow
def test_dask_cluster_takes_a_second_run(scheduler: str) -> None:
    files = [PAPER / f"{NAMES[0]}.json"]
    again = run(files, METHODS, CONFIG, engine="dask", scheduler=scheduler, progress=False)
    assert len(again["results"]) == len(METHODS)  # type: ignore[arg-type]
    alone = run(files, METHODS, CONFIG, workers=1, progress=False)
    assert _strip(again) == _strip(alone)


def test_instance_files_follow_manifest() -> None:
    files = instance_files(PAPER)
    assert len(files) == 108 and files[0].name == "L_A1.json"
