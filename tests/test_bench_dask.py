"""Scale-out: a Dask local cluster of 2 workers yields the same results as the process pool."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uavplan.bench.run import RunConfig, instance_files, run

ROOT = Path(__file__).parent.parent
PAPER = ROOT / "benchmarks" / "paper"
NAMES = ["n05/H_C3", "n07/L_A2", "n09/M_C1"]
VOLATILE = ("wall_ms",)


def _strip(doc: dict[str, object]) -> str:
    rows = [{k: v for k, v in r.items() if k not in VOLATILE} for r in doc["results"]]  # type: ignore[attr-defined]
    return json.dumps(rows, sort_keys=True)


def test_dask_local_cluster_same_results(tmp_path: Path) -> None:
    distributed = pytest.importorskip("dask.distributed")
    files = [PAPER / f"{n}.json" for n in NAMES]
    config = RunConfig(time_limit_s=0.5, repeats=1, iterations=800)
    methods = ["greedy", "anneal", "exact"]
    pool = run(files, methods, config, workers=2, progress=False, suite=str(PAPER))
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        dask = run(
            files,
            methods,
            config,
            engine="dask",
            scheduler=cluster.scheduler_address,
            progress=False,
            suite=str(PAPER),
        )
    assert _strip(pool) == _strip(dask)
    assert dask["meta"]["engine"] == "dask"  # type: ignore[index]
    local = run(files[:1], methods, config, engine="dask", workers=2, progress=False)
    assert len(local["results"]) == 3  # type: ignore[arg-type]


def test_instance_files_follow_manifest() -> None:
    files = instance_files(PAPER)
    assert len(files) == 108 and files[0].name == "L_A1.json"
