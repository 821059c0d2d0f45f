"""Exact's bounded kernel layer by layer: what it stores at each visited-set size.

``exact_labels.py`` gives an instance's totals; this script says where they come from. It
runs the bounded kernel's own layer loop from Python (the compiled ``problem_bounds``,
``grow_layer`` and ``regroup`` of :mod:`uavplan.solvers._kernels.exact_bounded`, from
exact's default incumbent, as ``exact.solve`` does) and prints per layer k (visited sets of
k waypoints): the candidate labels created, the labels stored, the states (visited set,
last waypoint) and the visited sets holding them, the labels per state (mean and most),
the share of the labels stored with no deadline missed so far, and the layer's wall time
(s). After the layers it prints the incumbent, the best plan found and the energy budget,
and checks the loop against the kernel itself: the same objective and the same totals of
labels stored and created as ``exact_bounded_kernel`` called once, or it stops with a
one-line error (so the loop here cannot drift from the kernel's unnoticed).

What the rows say about a bound: with about one label per state, dominance between labels
has nothing left to remove, and only a bound that drops whole states (a tighter completion
bound) stores fewer; a state can only be dropped where its label cannot beat the best, so
the share with no miss yet, against the incumbent's misses, says which bound has to do it.

Run: ``python3 benchmarks/exact_layers.py --sizes 25 --only service_M_C2`` (``--suite
paper``; ``--time-limit`` s per instance, 60 by default; ``--png FILE`` plots the labels
stored per layer, one line per instance, with matplotlib). Figures in docs/performance.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))  # the instances of a suite, chosen as exact_labels.py does
from exact_labels import instances, size_list  # noqa: E402

HEADER = (
    f"{'k':>3} {'created':>10} {'stored':>9} {'states':>9} {'sets':>8} {'per state':>9}"
    f" {'most':>4} {'no miss':>7} {'s':>6}"
)


def layer_row(row: dict[str, Any]) -> str:
    """One layer's line under :data:`HEADER`."""
    per = row["stored"] / row["states"] if row["states"] else 0.0
    share = 100.0 * row["no_miss"] / row["stored"] if row["stored"] else 0.0
    return (
        f"{row['k']:>3} {row['created']:>10} {row['stored']:>9} {row['states']:>9}"
        f" {row['sets']:>8} {per:>9.2f} {row['most']:>4} {share:>6.1f}% {row['wall_s']:>6.2f}"
    )


def census(
    problem: Any, limit: float, on_layer: Callable[[int, Any, Any], None] | None = None
) -> dict[str, Any]:
    """The bounded kernel's layers on ``problem`` from exact's default incumbent, within
    ``limit`` s: per layer its counts (:func:`layer_row`'s keys), the incumbent, the best
    (misses, skips, energy Wh), the status (0 done, 2 time limit, 3 label limit) and the
    totals, beside those of ``exact_bounded_kernel`` itself. ``on_layer(k, layer, best)``,
    if given, sees each finished layer as the next one is grown from it (the kernel's
    ``Prev`` tuple) and the best plan then (misses, skips, Wh, trail entry)."""
    import numpy as np

    from uavplan.solvers import exact
    from uavplan.solvers._kernels.common import better, now, power_row
    from uavplan.solvers._kernels.exact_bounded import (
        exact_bounded_kernel,
        problem_bounds,
    )
    from uavplan.solvers._kernels.exact_bounded_layers import grow_layer, regroup
    from uavplan.solvers.base import arrays

    if problem.timing != "cruise":
        raise SystemExit(f"{problem.name}: the bounded kernel plans cruise timing only")
    a = arrays(problem)
    inc = exact.default_incumbent(problem, a, seed=0, time_limit_s=limit / 2)
    kind, pp, dist, pay, dl, sv, levels, mtom, m0, budget = a[:10]
    n = dist.shape[0] - 1
    cap = exact.MAX_LABELS
    t0 = now()
    fixed = problem_bounds(kind, pp, dist, pay, dl, sv, levels, mtom, m0)
    trail = (np.empty(cap + 1, np.int32), np.empty(cap + 1, np.int8), np.empty(cap + 1, np.int8))
    trail[0][0], trail[1][0], trail[2][0] = -1, 0, -1
    best = (inc.missed, len(inc.skipped), inc.energy_wh, -2)
    if better(n, n, 0.0, *best[:3]):
        best = (n, n, 0.0, -1)  # flying nowhere is better
    one = np.zeros(1, dtype=np.int64)
    power = np.empty((1, levels.size))
    power_row(kind, pp, m0, levels, mtom, power[0], True)
    prev = (np.zeros(1), np.zeros(1), np.zeros(1, dtype=np.int8), 0, one - 1, one.copy(),
            one + 1, one.copy(), np.array([0, 1], dtype=np.int64), np.full(1, m0), one.copy(),
            power)  # fmt: skip
    used, created, status = 1, 0, 0
    rows: list[dict[str, Any]] = []
    for k in range(1, n + 1):
        if prev[7].size == 0:
            break
        w0 = time.perf_counter()
        status, now_used, made, best, layer = grow_layer(
            kind, pp, dist, pay, dl, sv, levels, mtom, m0, budget, k, fixed, prev, trail,
            used, cap, best, t0, limit, 0, prev[7].size,
        )  # fmt: skip
        pool_t, pool_e, pool_m, base, last, start, cnt, sets, mass, nst, rows_p, power = layer
        order, g_set, g_first, g_mass, g_row = regroup(sets, last, mass, rows_p, nst)
        stored = now_used - used
        rows.append({
            "k": k, "created": int(made), "stored": int(stored), "states": int(nst),
            "sets": int(g_set.size), "most": int(cnt[:nst].max()) if nst else 0,
            "no_miss": int((pool_m[:stored] == 0).sum()),
            "wall_s": time.perf_counter() - w0,
        })  # fmt: skip
        used, created = now_used, created + int(made)
        if status != 0:
            break
        prev = (pool_t, pool_e, pool_m, base, last[order], start[order], cnt[order],
                g_set, g_first, g_mass, g_row, power)  # fmt: skip
        if on_layer is not None:
            on_layer(k, prev, best)
    bound = (inc.missed, len(inc.skipped), inc.energy_wh, limit, cap)
    ref = exact_bounded_kernel(*a[:10], *bound)
    return {
        "name": problem.name,
        "n": int(n),
        "layers": rows,
        "status": int(status),
        "incumbent": (inc.missed, len(inc.skipped), inc.energy_wh, inc.method),
        "best": (int(best[0]), int(best[1]), float(best[2])),
        "budget_wh": float(budget),
        "stored": used,  # as the kernel counts: the trail entries, its root included
        "created": created,
        "kernel": (int(ref[4]), int(ref[5]), float(ref[6]), int(ref[7]), int(ref[8])),
        "kernel_status": int(ref[0]),
    }


def check(c: dict[str, Any]) -> None:
    """Stop with one line unless the loop here gave the kernel's own result (a run cut short
    by a limit is not compared: the two runs stop at different moments)."""
    if c["status"] != 0 or c["kernel_status"] in (2, 3):
        return
    mine = (*c["best"], c["stored"], c["created"])
    if mine != c["kernel"]:
        raise SystemExit(
            f"{c['name']}: the layer loop gave {mine}, exact_bounded_kernel {c['kernel']}"
            " (misses, skips, Wh, labels stored, created): update the loop here"
        )


def report(c: dict[str, Any]) -> str:
    """An instance's census as text: the layers, then the incumbent, best and budget."""
    lines = [c["name"], HEADER, *(layer_row(r) for r in c["layers"])]
    m, s, e, method = c["incumbent"]
    bm, bs, be = c["best"]
    done = {0: "proven", 2: "stopped by the time limit", 3: "stopped by the label limit"}
    half = [r for r in c["layers"] if r["k"] <= c["n"] // 2]
    wall = sum(r["wall_s"] for r in c["layers"])
    stored = sum(r["stored"] for r in c["layers"])
    states = sum(r["states"] for r in c["layers"])
    lines.append(
        f"labels per state {stored / max(states, 1):.3f}; the first half of the layers (k <="
        f" {c['n'] // 2}): {100 * sum(r['wall_s'] for r in half) / max(wall, 1e-12):.0f} % of"
        f" the time, {100 * sum(r['stored'] for r in half) / max(stored, 1):.0f} % of the"
        " labels stored"
    )
    lines.append(
        f"incumbent ({method}) missed {m} skipped {s} {e:.3f} Wh; best missed {bm} skipped"
        f" {bs} {be:.3f} Wh ({done[c['status']]}); budget {c['budget_wh']:.3f} Wh;"
        f" {c['stored']} labels stored, {c['created']} created"
    )
    return "\n".join(lines)


def plot(censuses: list[dict[str, Any]], path: Path) -> None:
    """Labels stored per layer, one line per instance, to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    colours = [plt.get_cmap("tab20")(i) for i in range(20)]
    for i, c in enumerate(censuses):
        ks = [r["k"] for r in c["layers"]]
        ax.plot(
            ks, [max(r["stored"], 1) for r in c["layers"]], marker=".", label=c["name"],
            color=colours[i % len(colours)], linestyle=("-", "--", ":")[i // len(colours) % 3],
        )  # fmt: skip
    ax.set_yscale("log")
    ax.set_xlabel("layer k (waypoints visited)")
    ax.set_ylabel("labels stored")
    ax.set_title("exact, bounded kernel: labels stored per layer")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line (bad values stop with one line)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--suite", choices=("paper", "scaling"), default="scaling")
    ap.add_argument("--sizes", default="25", help="Comma-separated sizes n.")
    ap.add_argument("--only", default="", help="Comma-separated instance names (e.g. M_C2).")
    ap.add_argument("--time-limit", type=float, default=60.0, help="Seconds per instance.")
    ap.add_argument("--png", type=Path, default=None, help="Plot the labels per layer here.")
    args = ap.parse_args(argv)
    args.size_list = size_list(args.sizes)
    if not args.time_limit > 0:
        raise SystemExit(f"--time-limit: must be > 0 s, got {args.time_limit:g}")
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse(argv)
    from uavplan.problem import problem_from_dict

    only = {x for x in args.only.split(",") if x}
    files = instances(args.suite, args.size_list, only)
    censuses = []
    for f in files:
        c = census(problem_from_dict(json.loads(f.read_text())), args.time_limit)
        check(c)
        print(report(c), flush=True)
        censuses.append(c)
    if args.png is not None:
        plot(censuses, args.png)
        print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
