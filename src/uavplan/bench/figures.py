"""The PNG figures of a benchmark report (matplotlib, ``bench`` extra): ``met_deadlines.png``,
``latency.png`` and, when a run has n > 10, ``scaling_latency.png`` (what each shows:
:mod:`uavplan.bench.report`)."""

from __future__ import annotations

import math
import statistics
from pathlib import Path
from typing import Any

from uavplan.bench import require
from uavplan.bench.headline import LABELS, Rows, rows_by

COLORS = {
    "greedy": "#9ecae1",
    "anneal": "#3182bd",
    "ils": "#756bb1",
    "exact": "#31a354",
    "ortools": "#e6550d",
    "pyvrp": "#fdae6b",
}


def write_figures(rows: Rows, h: dict[str, Any], out: Path) -> list[str]:
    """Write the figures a run has data for into ``out``; returns their file names."""
    require("matplotlib", "bench")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    names = []
    methods: list[str] = h["methods"]
    ns: list[int] = h["ns"]
    by_n = rows_by(rows, "n")
    paper_ns = [n for n in ns if n <= 10]
    if paper_ns:
        cols = 2
        nrows = math.ceil(len(paper_ns) / cols)
        fig, axes = plt.subplots(nrows, cols, figsize=(14, 3.2 * nrows), squeeze=False)
        for ax, n in zip(axes.flat, paper_ns, strict=False):
            insts = list(dict.fromkeys(r["instance"] for r in by_n[n]))
            width = 0.8 / max(1, len(methods))
            for k, m in enumerate(methods):
                vals = {r["instance"]: r["met"] for r in by_n[n] if r["method"] == m}
                xs = [i + (k - (len(methods) - 1) / 2) * width for i in range(len(insts))]
                ax.bar(xs, [vals.get(s, 0) for s in insts], width, color=COLORS[m], label=LABELS[m])
            ax.axhline(n, color="grey", lw=0.8, ls="--")
            ax.set_xticks(range(len(insts)))
            ax.set_xticklabels([s.split("/")[-1] for s in insts], rotation=60, fontsize=7)
            ax.set_ylim(0, n + 0.8)
            ax.set_ylabel("met deadlines")
            ax.set_title(f"{n} waypoints", fontsize=10)
        for ax in list(axes.flat)[len(paper_ns) :]:
            ax.set_visible(False)
        handles, labels = axes.flat[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="upper center", ncol=len(methods), fontsize=9)
        fig.tight_layout(rect=(0, 0, 1, 0.95))
        fig.savefig(out / "met_deadlines.png", dpi=110)
        plt.close(fig)
        names.append("met_deadlines.png")

        fig, ax = plt.subplots(figsize=(7, 4))
        x = list(range(len(paper_ns)))

        def mean_ms(m: str, n: int) -> float:
            w = [r["wall_ms"] for r in by_n[n] if r["method"] == m]
            return statistics.mean(w) if w else float("nan")

        if "greedy" in methods:
            g = [mean_ms("greedy", n) for n in paper_ns]
            ax.bar([i - 0.2 for i in x], g, 0.4, color=COLORS["greedy"], label="greedy")
            if "anneal" in methods:
                a = [mean_ms("anneal", n) for n in paper_ns]
                ax.bar(
                    [i - 0.2 for i in x],
                    a,
                    0.4,
                    bottom=g,
                    color=COLORS["anneal"],
                    label="annealing (stacked on greedy)",
                )
        if "exact" in methods:
            e = [mean_ms("exact", n) for n in paper_ns]
            ax.bar([i + 0.2 for i in x], e, 0.4, color=COLORS["exact"], label="exact")
        ax.set_yscale("log")
        lows = [mean_ms(m, n) for m in ("greedy", "exact") if m in methods for n in paper_ns]
        finite = [v for v in lows if v > 0 and math.isfinite(v)]
        if finite:
            ax.set_ylim(bottom=min(finite) / 3)
        ax.set_xticks(x)
        ax.set_xticklabels([str(n) for n in paper_ns])
        ax.set_xlabel("waypoints")
        ax.set_ylabel("average latency (ms, log scale)")
        ax.legend(fontsize=8)
        ax.set_title("Average planning latency per n (this machine)", fontsize=10)
        fig.tight_layout()
        fig.savefig(out / "latency.png", dpi=110)
        plt.close(fig)
        names.append("latency.png")
    if max(ns) > 10:
        fig, ax = plt.subplots(figsize=(9, 4))
        for m in methods:
            pts = [
                (n, statistics.median(r["wall_ms"] for r in by_n[n] if r["method"] == m))
                for n in ns
                if any(r["method"] == m for r in by_n[n])
            ]
            ax.plot(
                [p[0] for p in pts], [p[1] for p in pts], "o-", color=COLORS[m], label=LABELS[m]
            )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(ns)
        ax.set_xticklabels([str(n) for n in ns])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("waypoints")
        ax.set_ylabel("median latency (ms)")
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        ax.set_title("Planning latency against n", fontsize=10)
        fig.tight_layout()
        fig.savefig(out / "scaling_latency.png", dpi=110)
        plt.close(fig)
        names.append("scaling_latency.png")
    return names
