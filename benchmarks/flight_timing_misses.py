"""Deadlines that l/V-timed plans report as met but miss when flown: the paper suite.

For every instance in benchmarks/paper (n = 5..10), the plan ``uavplan.solve(..., "auto")``
makes under the paper's cruise timing (l / V, service-time hovers) is judged again, same
order and speeds, under flight timing for ArduCopter and for PX4
(:mod:`uavplan.bench.flight_misses`: the shipped fits, 30 m altitude, 2 s least hover).
Prints per size and in total: the deadlines the cruise plan reports met, how many of them
flight timing misses, how many plans miss at least one, and how many become infeasible
(energy beyond the budget once the climb, the S-curves and the landing are counted).
``uavplan bench run`` stores the same check in every cruise-timed row and ``bench report``
tabulates it per method.

Run: ``python3 benchmarks/flight_timing_misses.py [--time-limit 1.0] [--sizes 5,6,7,8,9,10]``.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

from rich.progress import track

import uavplan
from uavplan.bench.flight_misses import flight_check, tabulate

SUITE = Path(__file__).resolve().parent / "paper"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=1.0, help="seconds per solve")
    ap.add_argument("--sizes", default="5,6,7,8,9,10")
    args = ap.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    paths = [p for n in sizes for p in sorted((SUITE / f"n{n:02d}").glob("*.json"))]
    rows = []
    for path in track(paths, "planning (cruise) and judging (flight)"):
        problem = uavplan.load_problem(path)
        plan = uavplan.solve(problem, "auto", time_limit_s=args.time_limit, seed=0)
        rows.append(
            {"n": problem.n, "feasible": plan.feasible, "flight_check": flight_check(problem, plan)}
        )
    print(
        f"{'n':>3s} {'firmware':9s} {'plans':>5s} {'met (cruise)':>12s} {'missed in flight':>16s}"
        f" {'plans with a miss':>17s} {'infeasible in flight':>20s}"
    )
    total: dict[str, list[int]] = defaultdict(lambda: [0, 0, 0, 0, 0])
    for (n, fw), r in tabulate(rows, ("n",)).items():
        print(f"{n:3d} {fw:9s} {r[0]:5d} {r[1]:12d} {r[2]:16d} {r[3]:17d} {r[4]:20d}")
        total[fw] = [a + b for a, b in zip(total[fw], r, strict=True)]
    for fw, r in total.items():
        share = 100.0 * r[2] / r[1] if r[1] else 0.0
        print(
            f"all {fw:9s} {r[0]:5d} {r[1]:12d} {r[2]:16d} {r[3]:17d} {r[4]:20d}"
            f"   ({share:.1f} % of the deadlines reported met)"
        )


if __name__ == "__main__":
    main()
