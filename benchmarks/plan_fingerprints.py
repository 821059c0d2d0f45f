"""Fingerprints of the plans every solver returns on the shipped instances.

One line per (instance, method): the instance, the method, a short hash of the plan's order,
speeds and ``repr`` of its energy (Wh), and its misses. Two runs print the same lines exactly
when every solver returns the same plans bit for bit, so a change to a kernel is proven
neutral by comparing the output before and after it::

    python3 benchmarks/plan_fingerprints.py > before.txt
    # ... change a kernel ...
    python3 benchmarks/plan_fingerprints.py > after.txt && diff before.txt after.txt

Instances: the paper suite, the scaling suite up to ``--max-n`` waypoints (15) and the
shipped examples; methods greedy, anneal, ils and exact at seed 0 with a time limit too long
to cut anything (the default 1e6 s), brute up to 8 waypoints. ``--timing flight --firmware
ardupilot`` fingerprints the plans under flight timing instead.
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

from rich.console import Console
from rich.progress import track

ROOT = Path(__file__).resolve().parent.parent


def instances(max_n: int) -> list[Path]:
    """The problem files fingerprinted: paper suite, scaling suite to ``max_n``, examples."""
    files = sorted((ROOT / "benchmarks" / "paper").glob("n*/*.json"))
    for d in sorted((ROOT / "benchmarks" / "scaling").glob("n*")):
        if int(d.name[1:]) <= max_n:
            files += sorted(d.glob("*.json"))
    files += sorted((ROOT / "src" / "uavplan" / "examples").glob("*.json"))
    return files


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--max-n", type=int, default=15, help="largest scaling instance (15)")
    ap.add_argument("--methods", default="greedy,anneal,ils,exact,brute")
    ap.add_argument("--time-limit", type=float, default=1e6)
    ap.add_argument("--timing", choices=("cruise", "flight"), default=None)
    ap.add_argument("--firmware", choices=("ardupilot", "px4"), default=None)
    ap.add_argument("--every", type=int, default=1, help="fingerprint every k-th instance")
    args = ap.parse_args()

    import uavplan
    from uavplan.flight.planning import with_timing
    from uavplan.problem import load_problem

    methods = args.methods.split(",")
    files = instances(args.max_n)[:: args.every]
    for f in track(files, description="fingerprinting", console=Console(stderr=True)):
        problem = load_problem(f)
        if args.timing is not None or args.firmware is not None:
            problem = with_timing(problem, args.timing, args.firmware)
        for method in methods:
            if method == "brute" and problem.n > 8:
                continue
            if method == "exact" and problem.n > 20:
                continue
            plan = uavplan.solve(problem, method, time_limit_s=args.time_limit, seed=0)
            key = repr((plan.order, plan.speeds_ms, plan.energy_wh)).encode()
            digest = hashlib.sha256(key).hexdigest()[:16]
            rel = f.relative_to(ROOT)
            print(f"{rel} {method} {digest} missed={plan.missed}", flush=True)


if __name__ == "__main__":
    main()
