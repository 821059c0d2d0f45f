"""Planning latency per method: random instances on the quad-1kg profile.

Prints, per instance size n, the median wall time (ms) of each method over instances and
repeats, measured after a JIT warm-up, plus how often exact proved the optimum and the
misses each method left. Run: ``python3 benchmarks/solver_speed.py [--sizes 10,12,15]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import uavplan
from uavplan.problem import Problem, problem_from_dict


def instance(n: int, seed: int, radius_m: float = 1500.0) -> Problem:
    """n waypoints uniform on a disc, medium parcels, deadlines within 3-8 m/s reach."""
    rng = np.random.default_rng(seed)
    wps = []
    for i in range(n):
        r = radius_m * np.sqrt(rng.random())
        th = rng.random() * 2 * np.pi
        wps.append(
            {
                "id": f"w{i}",
                "x_m": float(r * np.cos(th)),
                "y_m": float(r * np.sin(th)),
                "payload_kg": float(rng.uniform(0.02, 0.08)),
                "deadline_s": float(rng.uniform(0.2, 1.0) * n * radius_m / 5.0),
                "app": f"app{i % 3}",
            }
        )
    return problem_from_dict(
        {
            "name": f"n{n}-s{seed}",
            "depot": {"x_m": 0, "y_m": 0},
            "waypoints": wps,
            "drone": "quad-1kg",
        }
    )


def timed(
    problem: Problem, method: str, repeats: int, time_limit_s: float
) -> tuple[float, uavplan.Plan]:
    best = None
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        best = uavplan.solve(problem, method, time_limit_s=time_limit_s)
        times.append((time.perf_counter() - t0) * 1e3)
    assert best is not None
    return statistics.median(times), best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sizes", default="10,12,15")
    ap.add_argument("--instances", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=30.0)
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    # warm-up: load or compile every kernel
    warm = instance(6, 0)
    for m in ("greedy", "anneal", "exact", "brute"):
        uavplan.solve(warm, m)
    methods = ["greedy", "anneal", "exact"]
    print(f"{'n':>3} {'method':>7} {'median ms':>10} {'max ms':>9} {'missed':>7} {'proven':>7}")
    for n in sizes:
        for m in methods:
            if m == "exact" and n > 20:
                continue
            lat, missed, proven = [], 0, 0
            reps = 1 if (m == "exact" and n >= 15) else args.repeats
            for s in range(args.instances):
                p = instance(n, 1000 + s)
                ms, plan = timed(p, m, reps, args.time_limit)
                lat.append(ms)
                missed += plan.missed
                proven += plan.optimal
            print(
                f"{n:>3} {m:>7} {statistics.median(lat):>10.2f} {max(lat):>9.2f} {missed:>7}"
                f" {proven:>4}/{args.instances}"
            )
        # the exact DP alone, given the anneal incumbent (what auto spends after annealing)
        lat = []
        for s in range(args.instances):
            p = instance(n, 1000 + s)
            inc = uavplan.solve(p, "anneal")
            from uavplan.solvers import exact

            t0 = time.perf_counter()
            exact.solve(p, incumbent=inc, time_limit_s=args.time_limit)
            lat.append((time.perf_counter() - t0) * 1e3)
        print(f"{n:>3} {'dp-only':>7} {statistics.median(lat):>10.2f} {max(lat):>9.2f}")


if __name__ == "__main__":
    main()
