"""The headline numbers of a benchmark run, as plain data (:func:`headline`), and what the report
and its figures share: rows grouped by a key, the methods present in the order of
:data:`uavplan.bench.run.METHODS`, and each method's label."""

from __future__ import annotations

import statistics
from collections import defaultdict
from typing import Any

from uavplan.bench.run import METHODS

LABELS = {
    "greedy": "greedy",
    "anneal": "anneal (greedy + SA)",
    "ils": "ils (iterated local search)",
    "exact": "exact (optimum)",
    "ortools": "OR-Tools TSP",
    "pyvrp": "PyVRP prize-collecting",
}
"""Each method's name in the report's tables and the figures' legends."""

Rows = list[dict[str, Any]]


def rows_by(rows: Rows, *keys: str) -> dict[Any, Rows]:
    """The rows grouped by the value of ``keys`` (one key: its value; more: their tuple)."""
    out: dict[Any, Rows] = defaultdict(list)
    for r in rows:
        out[tuple(r[k] for k in keys) if len(keys) > 1 else r[keys[0]]].append(r)
    return out


def methods_in(rows: Rows) -> list[str]:
    """The methods the rows hold, in the order of :data:`uavplan.bench.run.METHODS`."""
    present = {r["method"] for r in rows}
    return [m for m in METHODS if m in present]


def headline(rows: Rows) -> dict[str, Any]:
    """The headline numbers of a run, as plain data (used by the report and the tests).

    Keys: ``met_pct[method][n]`` (deadlines met, %), ``missed[method][n]``,
    ``anneal_optimal_share`` (instances where anneal's misses and skips equal the
    optimum's), ``exact_ms[n]`` (median, max wall ms), ``exact_proven[n]`` (proven count,
    instances), ``largest_n_proven_within_s`` ({10: n, 60: n}), ``anneal_gap[n]`` (mean and
    max extra misses over the best known plan).
    """
    methods = methods_in(rows)
    by_n = rows_by(rows, "n")
    ns = sorted(by_n)
    met_pct: dict[str, dict[int, float]] = {}
    missed: dict[str, dict[int, int]] = {}
    for m in methods:
        met_pct[m], missed[m] = {}, {}
        for n in ns:
            sel = [r for r in by_n[n] if r["method"] == m]
            if sel:
                met_pct[m][n] = 100.0 * sum(r["met"] for r in sel) / sum(r["n"] for r in sel)
                missed[m][n] = sum(r["missed"] for r in sel)
    inst = rows_by(rows, "instance")
    best: dict[str, tuple[int, int]] = {
        name: min((r["missed"], r["skipped"]) for r in rs) for name, rs in inst.items()
    }
    opt: dict[str, dict[str, Any]] = {
        r["instance"]: r for r in rows if r["method"] == "exact" and r["optimal"]
    }
    same = [
        (r["missed"], r["skipped"]) == (opt[r["instance"]]["missed"], opt[r["instance"]]["skipped"])
        for r in rows
        if r["method"] == "anneal" and r["instance"] in opt
    ]
    exact_ms: dict[int, tuple[float, float]] = {}
    exact_proven: dict[int, tuple[int, int]] = {}
    for n in ns:
        ex = [r for r in by_n[n] if r["method"] == "exact"]
        if ex:
            walls = [r["wall_ms"] for r in ex]
            exact_ms[n] = (statistics.median(walls), max(walls))
            exact_proven[n] = (sum(bool(r["optimal"]) for r in ex), len(ex))
    largest: dict[int, int | None] = {}
    for limit_s in (10, 60):
        ok = [
            n
            for n in ns
            if any(r["method"] == "exact" for r in by_n[n])
            and all(
                r["optimal"] and r["wall_ms"] <= limit_s * 1e3
                for r in by_n[n]
                if r["method"] == "exact"
            )
        ]
        largest[limit_s] = max(ok) if ok else None
    gap: dict[int, tuple[float, int, int]] = {}
    for n in ns:
        an = [r for r in by_n[n] if r["method"] == "anneal"]
        if an:
            g = [r["missed"] - best[r["instance"]][0] for r in an]
            gap[n] = (statistics.mean(g), max(g), sum(x == 0 for x in g))
    return {
        "ns": ns,
        "methods": methods,
        "met_pct": met_pct,
        "missed": missed,
        "anneal_optimal": (sum(same), len(same)),
        "exact_ms": exact_ms,
        "exact_proven": exact_proven,
        "largest_n_proven_within_s": largest,
        "anneal_gap": gap,
    }
