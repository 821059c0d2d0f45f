"""Planning latency per method: random instances on the quad-1kg profile.

Prints, per instance size n, the median wall time (ms) of each method over instances and
repeats, plus how often exact proved the optimum and the misses each method left, and the
exact DP alone given the annealing plan (what ``auto`` spends after annealing).

The instances are the bench's ``random`` ones (:func:`uavplan.bench.generate.random_instance`,
seeds 1000, 1001, ...) and the timing is the bench runner's
(:func:`uavplan.bench.run.run_instance`: JIT warm-up once, then the median of ``--repeats``
runs, one run only when the first takes over ``REPEAT_ABOVE_MS``).
Run: ``python3 benchmarks/solver_speed.py [--sizes 10,12,15] [--instances 10]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import uavplan
from uavplan.bench.generate import random_instance
from uavplan.bench.run import SOLVER_METHODS, RunConfig, run_instance
from uavplan.problem import problem_from_dict
from uavplan.solvers import exact

FIRST_SEED = 1000


def dp_alone_ms(doc: dict[str, object], time_limit_s: float) -> float:
    """Wall time (ms) of the exact DP given the annealing plan as its incumbent."""
    problem = problem_from_dict(doc)
    incumbent = uavplan.solve(problem, "anneal")
    t0 = time.perf_counter()
    exact.solve(problem, incumbent=incumbent, time_limit_s=time_limit_s)
    return (time.perf_counter() - t0) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sizes", default="10,12,15")
    ap.add_argument("--instances", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=30.0)
    args = ap.parse_args()
    config = RunConfig(time_limit_s=args.time_limit, repeats=args.repeats)
    print(f"{'n':>3} {'method':>7} {'median ms':>10} {'max ms':>9} {'missed':>7} {'proven':>7}")
    for n in (int(s) for s in args.sizes.split(",")):
        docs = [random_instance(n, FIRST_SEED + s) for s in range(args.instances)]
        rows = [row for d in docs for row in run_instance(json.dumps(d), SOLVER_METHODS, config)]
        for method in SOLVER_METHODS:
            mine = [r for r in rows if r["method"] == method]
            if not mine:  # exact past its size limit
                continue
            lat = [float(r["wall_ms"]) for r in mine]
            missed = sum(int(r["missed"]) for r in mine)
            proven = sum(bool(r["optimal"]) for r in mine)
            print(
                f"{n:>3} {method:>7} {statistics.median(lat):>10.2f} {max(lat):>9.2f}"
                f" {missed:>7} {proven:>4}/{len(mine)}"
            )
        if any(r["method"] == "exact" for r in rows):
            lat = [dp_alone_ms(d, args.time_limit) for d in docs]
            print(f"{n:>3} {'dp-only':>7} {statistics.median(lat):>10.2f} {max(lat):>9.2f}")


if __name__ == "__main__":
    main()
