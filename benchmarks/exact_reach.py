"""Reach of the exact solver: wall time, proofs, labels and peak memory per suite size.

For each size n of a suite (``benchmarks/scaling/nNNN`` or ``benchmarks/paper/nNN``) and each
exact kernel, one fresh process solves every instance of that size in turn with
``exact.solve(problem, kernel=K, time_limit_s=T)`` (the incumbent is exact's default unless
``--incumbent`` names a method to run first, untimed) and prints the median and largest wall
time (s), how many were proven optimal, the median labels stored and the process's peak
resident memory (MB). The greedy median of the same instances is printed beside, measured in
the same process. Kernels are compiled on a small instance first.

Run: ``python3 benchmarks/exact_reach.py --suite scaling --sizes 12,15,20``
(``--kernels layered,bounded``, or ``default`` for the kernel exact picks, ``--time-limit
10``, ``--incumbent default``).
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent


def one_size(suite: str, n: int, kernel: str, limit: float, incumbent: str) -> dict[str, float]:
    """Solve every instance of size ``n`` (in this process); returns the figures."""
    import uavplan
    from uavplan.problem import problem_from_dict
    from uavplan.solvers import exact

    folder = ROOT / suite / (f"n{n:02d}" if suite == "paper" else f"n{n:03d}")
    probs = [problem_from_dict(json.loads(f.read_text())) for f in sorted(folder.glob("*.json"))]
    warm = problem_from_dict(json.loads((ROOT / "paper" / "n05" / "M_A1.json").read_text()))
    chosen = None if kernel == "default" else kernel
    exact.solve(warm, kernel=chosen)
    exact.solve(warm, kernel="bounded")  # exact's default under cruise timing
    uavplan.solve(warm, "greedy")
    uavplan.solve(warm, "ils")  # exact's incumbent search past 7 waypoints
    if incumbent != "default":
        uavplan.solve(warm, incumbent)
    walls, greedy, labels, proven = [], [], [], 0
    for p in probs:
        t0 = time.perf_counter()
        uavplan.solve(p, "greedy")
        greedy.append(time.perf_counter() - t0)
        inc = uavplan.solve(p, incumbent) if incumbent != "default" else None
        t0 = time.perf_counter()
        plan = exact.solve(p, kernel=chosen, time_limit_s=limit, incumbent=inc)
        walls.append(time.perf_counter() - t0)
        labels.append(float(plan.stats.get("labels_stored", 0)))
        proven += bool(plan.optimal)
    return {
        "n": n,
        "instances": len(probs),
        "median_s": statistics.median(walls),
        "max_s": max(walls),
        "greedy_median_s": statistics.median(greedy),
        "proven": proven,
        "median_labels": statistics.median(labels),
        "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--suite", default="scaling")
    ap.add_argument("--sizes", default="12,15,20")
    ap.add_argument("--kernels", default="layered,bounded")
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--incumbent", default="default")
    ap.add_argument("--one", nargs=2, help=argparse.SUPPRESS)  # internal: n kernel
    args = ap.parse_args()
    if args.one:
        fig = one_size(args.suite, int(args.one[0]), args.one[1], args.time_limit, args.incumbent)
        print(json.dumps(fig))
        return
    print(f"{'n':>3} {'kernel':>8} {'median s':>9} {'max s':>8} {'greedy ms':>9}"
          f" {'proven':>7} {'labels':>9} {'peak MB':>8}")  # fmt: skip
    for n in (int(s) for s in args.sizes.split(",")):
        for kernel in args.kernels.split(","):
            cmd = [sys.executable, __file__, "--suite", args.suite, "--incumbent",
                   args.incumbent, "--time-limit", str(args.time_limit), "--one", str(n),
                   kernel]  # fmt: skip
            out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
            f = json.loads(out.strip().splitlines()[-1])
            print(f"{n:>3} {kernel:>8} {f['median_s']:>9.4f} {f['max_s']:>8.3f}"
                  f" {f['greedy_median_s'] * 1e3:>9.3f} {f['proven']:>3}/{f['instances']:<3}"
                  f" {f['median_labels']:>9.0f} {f['peak_mb']:>8.0f}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
