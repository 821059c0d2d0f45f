"""Where exact's time goes: the phases of ``exact.solve`` timed one by one, per suite size.

``exact.solve`` under cruise timing runs, in order: the kernel arrays
(:func:`uavplan.solvers.base.arrays`), greedy's kernel, the incumbent's ils search from
greedy's plan (:func:`uavplan.solvers.exact.incumbent_evaluations` evaluations; its first
part builds ils's screening tables over the carried mass, timed here on its own), the
incumbent's evaluation by the schedule evaluator, the bounded DP kernel, and the evaluation
of the DP's plan when it beats the incumbent. This script runs those same calls in that
order, times each (the median over ``--repeats`` runs after a warm-up), checks that the
kernel's result is the plan ``exact.solve`` returns, and prints per phase the median over
the instances (ms) and its share of the sum, beside the medians of ``exact.solve`` itself
and of greedy (``uavplan.solve(problem, "greedy")``) measured in the same run, and their
ratio (the bench report's "exact / greedy at n = 10").

Run: ``python3 benchmarks/exact_phases.py`` (the paper suite at n = 10; ``--suite scaling
--sizes 12,15``, ``--repeats 15``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent
PHASES = (
    "arrays",
    "greedy kernel",
    "ils tables",
    "ils search",
    "incumbent evaluation",
    "DP kernel",
    "plan evaluation",
)


def median_ms(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    """Median wall time (ms) of ``fn()`` over ``repeats`` runs, and its last result."""
    walls = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        walls.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(walls), out


def phases_of(problem: Any, repeats: int) -> dict[str, float]:
    """The phases' median times (ms) on one problem, plus ``exact.solve``'s and greedy's."""
    import uavplan
    from uavplan.solvers import exact, ils
    from uavplan.solvers._kernels.exact_bounded import exact_bounded_kernel
    from uavplan.solvers._kernels.greedy import greedy_kernel
    from uavplan.solvers._kernels.ils import screen_for
    from uavplan.solvers._kernels.ils_tables import timing_mode
    from uavplan.solvers.base import arrays, plan_from_levels

    limit = 10.0
    out: dict[str, float] = {}
    reference = exact.solve(problem, time_limit_s=limit)  # warm-up too
    out["arrays"], _ = median_ms(lambda: arrays(problem), repeats)
    a = arrays(problem)
    out["greedy kernel"], g = median_ms(lambda: greedy_kernel(a, limit / 4), repeats)
    order, nv, lvl, m, s, e = g[:6]
    budget = exact.incumbent_evaluations(problem.n)
    method = "greedy"
    out["ils tables"] = out["ils search"] = 0.0
    if budget > 0:
        mode = timing_mode(a)
        out["ils tables"], _ = median_ms(lambda: screen_for(a, mode), repeats)
        visited = [int(i) for i in order[:nv]]
        search_ms, found = median_ms(
            lambda: ils.search_from(
                a, visited, lvl, evaluations=budget, seed=0, time_limit_s=limit / 4
            ),
            repeats,
        )
        out["ils search"] = max(search_ms - out["ils tables"], 0.0)
        order, nv, lvl, m, s, e = found[:6]
        method = "ils"
    claimed = (int(m), int(s), float(e))
    out["incumbent evaluation"], inc = median_ms(
        lambda: plan_from_levels(
            problem, a, order, nv, lvl, method=method, optimal=False, stats={}, claimed=claimed
        ),
        repeats,
    )
    bound = (inc.missed, len(inc.skipped), inc.energy_wh, limit, exact.MAX_LABELS)
    out["DP kernel"], r = median_ms(lambda: exact_bounded_kernel(*a[:10], *bound), repeats)
    status, d_order, d_nv, d_lvl, d_m, d_s, d_e = r[:7]
    out["plan evaluation"] = 0.0
    plan = inc
    if int(status) != 1:
        d_claimed = (int(d_m), int(d_s), float(d_e))

        def final() -> Any:
            return plan_from_levels(
                problem, a, d_order, d_nv, d_lvl, method="exact", optimal=True, stats={},
                claimed=d_claimed,
            )  # fmt: skip

        out["plan evaluation"], plan = median_ms(final, repeats)
    if plan.order != reference.order or plan.speeds_ms != reference.speeds_ms:
        raise SystemExit(f"{problem.name}: the phases' plan is not exact.solve's")
    out["exact.solve"], _ = median_ms(lambda: exact.solve(problem, time_limit_s=limit), repeats)
    uavplan.solve(problem, "greedy")
    out["greedy"], _ = median_ms(lambda: uavplan.solve(problem, "greedy"), repeats)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--suite", choices=("paper", "scaling"), default="paper")
    ap.add_argument("--sizes", default="10", help="Comma-separated sizes n.")
    ap.add_argument("--repeats", type=int, default=15, help="Runs per phase (the median).")
    args = ap.parse_args()
    if args.repeats < 1:
        raise SystemExit("--repeats: must be >= 1")
    from uavplan.problem import problem_from_dict

    for n in (int(x) for x in args.sizes.split(",")):
        folder = ROOT / args.suite / (f"n{n:02d}" if args.suite == "paper" else f"n{n:03d}")
        files = sorted(folder.glob("*.json"))
        if not files:
            raise SystemExit(f"no instances in {folder}")
        rows = [
            phases_of(problem_from_dict(json.loads(f.read_text())), args.repeats) for f in files
        ]
        med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
        total = sum(med[k] for k in PHASES)
        print(f"{args.suite} n = {n}: {len(rows)} instances, median over them (ms)")
        for k in PHASES:
            print(f"  {k:<22} {med[k]:8.3f}  {100 * med[k] / total:5.1f} %")
        print(f"  {'sum of the phases':<22} {total:8.3f}")
        print(f"  {'exact.solve':<22} {med['exact.solve']:8.3f}")
        print(f"  {'greedy':<22} {med['greedy']:8.3f}")
        print(f"  exact / greedy: {med['exact.solve'] / med['greedy']:.1f}x")


if __name__ == "__main__":
    main()
