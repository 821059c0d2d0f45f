"""``report.md`` and PNG figures from a results folder.

Figures (matplotlib, ``bench`` extra):

- ``met_deadlines.png``: met deadlines per benchmark, one panel per n, one bar per method
  (the paper's "Comparative analysis of solutions");
- ``latency.png``: average planning latency per n, greedy with annealing stacked on top
  (log scale) and exact beside (the paper's latency figure; ours are this machine's times);
- ``scaling_latency.png`` (when a run has n > 10): median latency per n for each method.

Headline numbers: deadlines met per n by each method and by the optimum (exact), the share
of instances where annealing reaches the optimum, the exact solver's time per n, the
baselines against ours, and for larger n the largest n that exact proves within 10 s and
60 s and annealing's gap to the best plan known.

The numbers are computed in :mod:`uavplan.bench.headline`, the figures drawn in
:mod:`uavplan.bench.figures`; this module writes the tables.
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from uavplan.bench.figures import write_figures
from uavplan.bench.flight_misses import tabulate
from uavplan.bench.headline import LABELS, Rows, headline, rows_by
from uavplan.bench.results import read_results

__all__ = ["PAPER_MET_PCT", "headline", "write_report"]

PAPER_MET_PCT = {5: 100, 6: 100, 7: 98, 8: 94, 9: 89, 10: 82}
"""Deadlines met (%) by the paper's method (greedy + annealing), per n, as it reports."""


def _pct(met: int, total: int) -> str:
    return "-" if total == 0 else f"{100.0 * met / total:.0f}%"


def _table(header: Sequence[str], body: Sequence[Sequence[Any]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in body]
    return [*lines, ""]


def _ms(x: float) -> str:
    if x >= 1000:
        return f"{x / 1000:.2f} s"
    return f"{x:.1f} ms" if x >= 1 else f"{x:.2f} ms"


def write_report(results: Path, out: Path) -> Path:
    """Write ``report.md`` and the figures into ``out`` from ``results/results.json``."""
    doc = read_results(results)
    rows: Rows = doc["results"]
    meta: dict[str, Any] = doc.get("meta", {})
    out.mkdir(parents=True, exist_ok=True)
    h = headline(rows)
    figures = write_figures(rows, h, out)
    lines = _markdown(rows, meta, h, figures)
    path = out / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def _markdown(rows: Rows, meta: dict[str, Any], h: dict[str, Any], figures: list[str]) -> list[str]:
    methods: list[str] = h["methods"]
    ns: list[int] = h["ns"]
    by_n = rows_by(rows, "n")
    cfg = meta.get("config", {})
    machine = meta.get("machine", {})
    lines = [
        f"# Benchmark report: {meta.get('suite', '?')} suite",
        "",
        f"- commit: `{meta.get('commit', '?')}`, run {meta.get('created', '?')},"
        f" {meta.get('instances', '?')} instances, methods {', '.join(methods)}",
        f"- time limit {cfg.get('time_limit_s')} s per method per instance (exact:"
        f" {cfg.get('exact_time_limit_s') or cfg.get('time_limit_s')} s), anneal"
        f" {cfg.get('iterations')} iterations, seed {cfg.get('seed')}, latency = median of"
        f" {cfg.get('repeats')} runs after warm-up (one run when the first exceeds 200 ms)",
        f"- engine {meta.get('engine')} with {meta.get('workers')} workers on"
        f" {machine.get('processor', '?')}, {machine.get('cpus', '?')} CPUs, Python"
        f" {machine.get('python', '?')}; {meta.get('elapsed_s', '?')} s in all",
        f"- timing {_timing(cfg)}",
        "- every row re-checked by the schedule evaluator (feasible, same met/missed/skipped"
        " and energy); baselines' orders are judged with our speed optimizer and evaluator",
        "",
        "## Deadlines met per n",
        "",
    ]
    proven = h.get("exact_proven", {})
    unproven = {n for n in ns if n in proven and proven[n][0] < proven[n][1]}

    def mark(m: str, n: int) -> str:
        return "*" if m == "exact" and n in unproven else ""

    body: list[list[Any]] = []
    for m in methods:
        body.append(
            [LABELS[m]]
            + [
                f"{h['met_pct'][m][n]:.0f}%{mark(m, n)}" if n in h["met_pct"][m] else "-"
                for n in ns
            ]
        )
    if set(ns) <= set(PAPER_MET_PCT):
        body.append(["paper's method, as published"] + [f"{PAPER_MET_PCT[n]}%" for n in ns])
    lines += _table(["method"] + [f"n = {n}" for n in ns], body)
    body = [
        [LABELS[m]]
        + [f"{h['missed'][m].get(n, '-')}{mark(m, n) if n in h['missed'][m] else ''}" for n in ns]
        + [str(sum(h["missed"][m].values()))]
        for m in methods
    ]
    lines += ["Missed deadlines (skipped waypoints count as missed), summed over instances:", ""]
    lines += _table(["method"] + [f"n = {n}" for n in ns] + ["all"], body)
    if unproven and "exact" in methods:
        sizes = ", ".join(str(n) for n in sorted(unproven))
        lines += [
            f"\\* n = {sizes}: exact did not prove every instance optimal within its time"
            " limit; there its figure is the best plan it found (see Exact solver below).",
            "",
        ]
    classes = sorted({r["class"] for r in rows if r["class"]}, key="LMH".find)
    if "exact" in methods and len(classes) > 1:
        lines += ["Deadlines met by the optimum per payload class:", ""]
        body = []
        for c in classes:
            cells = []
            for n in ns:
                sel = [r for r in by_n[n] if r["method"] == "exact" and r["class"] == c]
                cells.append(_pct(sum(r["met"] for r in sel), sum(r["n"] for r in sel)))
            body.append([c, *cells])
        lines += _table(["class"] + [f"n = {n}" for n in ns], body)
    if "anneal" in methods and "exact" in methods and h["anneal_optimal"][1]:
        a, t = h["anneal_optimal"]
        lines += [
            f"Annealing reaches the optimum's misses and skips on **{a} of {t}** instances"
            f" ({_pct(a, t)}).",
            "",
        ]
    if h["exact_ms"]:
        lines += ["## Exact solver", ""]
        body = [
            [
                n,
                _ms(h["exact_ms"][n][0]),
                _ms(h["exact_ms"][n][1]),
                f"{h['exact_proven'][n][0]}/{h['exact_proven'][n][1]}",
            ]
            for n in ns
            if n in h["exact_ms"]
        ]
        lines += _table(["n", "median time", "max time", "proven optimal"], body)
        big = h["largest_n_proven_within_s"]
        if max(ns) > 10:
            lines += [
                f"Largest n at which exact proves every instance within 10 s: **{big[10]}**;"
                f" within 60 s: **{big[60]}** (exact accepts n <= 40 under cruise timing,"
                " 20 under flight).",
                "",
            ]
    lines += ["## Latency per n (median of instances)", ""]
    body = []
    for m in methods:
        cells = []
        for n in ns:
            w = [r["wall_ms"] for r in by_n[n] if r["method"] == m]
            cells.append(_ms(statistics.median(w)) if w else "-")
        body.append([LABELS[m], *cells])
    lines += _table(["method"] + [f"n = {n}" for n in ns], body)
    lines += _baselines(rows, methods)
    lines += _flown(rows, methods)
    if h["anneal_gap"] and max(ns) > 10:
        lines += ["## Annealing against the best plan known", ""]
        body = [
            [
                n,
                f"{g[0]:.2f}",
                g[1],
                f"{g[2]}/{len([r for r in by_n[n] if r['method'] == 'anneal'])}",
            ]
            for n, g in sorted(h["anneal_gap"].items())
        ]
        lines += _table(["n", "mean extra misses", "max extra misses", "instances at best"], body)
        lines += [
            "The best plan known of an instance is the one with fewest misses (then skips)"
            " over all methods run; where exact proves optimality, it is the optimum.",
            "",
        ]
    if figures:
        lines += ["## Figures", ""] + [f"![{f}]({f})" for f in figures] + [""]
    return lines


def _timing(cfg: dict[str, Any]) -> str:
    """The run's timing for the report's header."""
    timing = cfg.get("timing") or "as each problem file says (cruise unless it names flight)"
    if cfg.get("timing") == "flight":
        fw = cfg.get("firmware") or "each problem's autopilot"
        hold = cfg.get("min_hold_s")
        timing += f" ({fw}, least hold {'as in the problem' if hold is None else f'{hold:g} s'});"
        timing += (
            " plans are solved under l / V and judged and repaired in flight, so none is proven"
            " optimal (exact's is the l / V optimum, judged in flight)"
        )
    return timing


def _flown(rows: Rows, methods: list[str]) -> list[str]:
    """Deadlines the cruise-timed plans report met and miss under flight timing."""
    table = tabulate(rows, ("method",))
    if not table:
        return []
    lines = [
        "## Cruise-timed plans flown",
        "",
        "Each cruise-timed plan (l / V legs, service-time hovers) judged again, same order and"
        " speeds, under flight timing for each autopilot (shipped fit, 30 m, 2 s least hold):"
        " the deadlines it reports met that the flight misses, and the plans that no longer"
        " fit the energy budget.",
        "",
    ]
    body = []
    for (m, fw), c in sorted(table.items(), key=lambda kv: (methods.index(kv[0][0]), kv[0][1])):
        share = f"{100.0 * c[2] / c[1]:.1f}%" if c[1] else "-"
        body.append([LABELS[m], fw, c[0], c[1], c[2], share, c[3], c[4]])
    lines += _table(
        [
            "method",
            "autopilot",
            "plans",
            "deadlines met (cruise)",
            "missed in flight",
            "share",
            "plans with a miss",
            "infeasible in flight",
        ],
        body,
    )
    return lines


def _baselines(rows: Rows, methods: list[str]) -> list[str]:
    """Side-by-side totals: misses, skips, feasibility, energy and time."""
    lines = ["## Methods side by side", ""]
    body: list[list[Any]] = []
    for m in methods:
        sel = [r for r in rows if r["method"] == m]
        if not sel:
            continue
        body.append(
            [
                LABELS[m],
                len(sel),
                sum(r["missed"] for r in sel),
                sum(r["skipped"] for r in sel),
                f"{sum(bool(r['feasible']) for r in sel)}/{len(sel)}",
                f"{statistics.mean(r['energy_wh'] for r in sel):.2f}",
                _ms(statistics.median(r["wall_ms"] for r in sel)),
            ]
        )
    lines += _table(
        [
            "method",
            "instances",
            "missed",
            "of which skipped",
            "energy-feasible",
            "mean energy Wh",
            "median time",
        ],
        body,
    )
    own = [
        (m, [r for r in rows if r["method"] == m and "own_feasible" in r.get("baseline", {})])
        for m in ("ortools", "pyvrp")
        if m in methods
    ]
    own = [(m, sel) for m, sel in own if sel]
    if own:
        lines += [
            "Each baseline's own plan (its order at its constant speed) judged by our",
            "evaluator, and the same order after our speed optimizer:",
            "",
        ]
        body = [
            [
                LABELS[m],
                f"{sum(bool(r['baseline']['own_feasible']) for r in sel)}/{len(sel)}",
                sum(int(r["baseline"]["own_missed"]) for r in sel),
                sum(r["missed"] for r in sel),
                sum(int(r["baseline"].get("truncated", 0)) for r in sel),
            ]
            for m, sel in own
        ]
        lines += _table(
            [
                "method",
                "own plan energy-feasible",
                "own plan missed",
                "missed with our speeds",
                "waypoints dropped to fit",
            ],
            body,
        )
    ten = [r for r in rows if r["n"] == 10]
    if ten and {"exact", "ortools", "pyvrp"} <= set(methods):
        k = len({r["instance"] for r in ten})
        got = {m: sum(r["missed"] for r in ten if r["method"] == m) for m in methods}
        lines += [
            f"At n = 10 ({k} instances) the misses are: exact {got['exact']}, anneal"
            f" {got.get('anneal', '-')}, OR-Tools {got['ortools']}, PyVRP {got['pyvrp']}"
            f" (OR-Tools {got['ortools'] / max(got['exact'], 1):.1f}x and PyVRP"
            f" {got['pyvrp'] / max(got['exact'], 1):.1f}x the optimum's). A prototype on 15"
            " random 10-waypoint instances counted 16 for exact, 63-66 for OR-Tools and 62"
            f" for PyVRP (about 4x). Of the optimum's {got['exact']} misses here,"
            f" {sum(r['skipped'] for r in ten if r['method'] == 'exact')} are waypoints it"
            " skips because the battery cannot afford them. Exact restricted to one fixed"
            " speed equals exact over the levels on quad-1kg: within 3-8 m/s its fastest"
            " level is also the cheapest per metre (see docs/power.md).",
            "",
        ]
    if {"ortools", "pyvrp"} & set(methods):
        lines += [
            "The baselines plan at one constant speed with the energy budget approximated by"
            " distance at the heaviest mass (a routing library cannot model a drone getting"
            " lighter); their orders are then given our best speed levels and judged by our"
            " evaluator, so every method is measured by the same energy model.",
            "",
        ]
    return lines
