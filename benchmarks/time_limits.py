"""Time limits and memory: does ``solve(p, method, time_limit_s=T)`` return within T + 0.2 s?

Each case runs in a fresh Python process: it builds a random instance (waypoints uniform on
a 1.5 km disc, parcels summing to under 0.9 kg, quad-1kg), warms the kernels up on a small
instance of the same kind, then times one in-process ``uavplan.solve`` call and reads the
process's peak resident memory during that call (Linux: the peak is reset just before the
call through ``/proc/self/clear_refs``; elsewhere it is the peak of the whole process).

Prints one row per case: mode (numba or pure Python), n, speed levels, method, the limit T,
the wall time of the call, the overrun (wall - T), the plan's status, and the peak and the
before-the-call resident memory (MB).

Run: ``python3 benchmarks/time_limits.py`` (all cases, a few minutes), or e.g.
``python3 benchmarks/time_limits.py --sizes 20 --methods exact --limits 1 --levels 61``;
``--files benchmarks/scaling/n020/*.json --methods exact --limits 60`` runs problem files
instead (each at its own speed levels).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

LEVEL_RANGES: dict[int, dict[str, float]] = {
    11: {},
    61: {"v_min_ms": 3.0, "v_max_ms": 15.0, "speed_step_ms": 0.2},
}
"""Speed levels -> the drone overrides that give them on quad-1kg (11: its own 3-8 m/s in
steps of 0.5; 61: 3-15 m/s, its thrust limit, in steps of 0.2)."""

MAX_N = {"exact": 20, "brute": 9}
"""Size limits of the methods that have one."""


def instance(n: int, seed: int = 0, levels: int = 11) -> Any:
    """n waypoints on a 1.5 km disc, parcels summing to under 0.9 kg, mixed deadlines."""
    from uavplan.problem import problem_from_dict

    rng = np.random.default_rng(seed)
    per = min(0.05, 0.6 / n)
    wps = []
    for i in range(n):
        r = 1500.0 * np.sqrt(rng.random())
        th = rng.random() * 2 * np.pi
        wps.append(
            {
                "id": f"w{i}",
                "x_m": float(r * np.cos(th)),
                "y_m": float(r * np.sin(th)),
                "payload_kg": float(rng.uniform(0.5, 1.5) * per),
                "deadline_s": float(rng.uniform(0.2, 1.0) * min(n, 20) * 300.0),
                "app": f"app{i % 3}",
            }
        )
    return problem_from_dict(
        {
            "name": f"n{n}-s{seed}",
            "depot": {"x_m": 0, "y_m": 0},
            "waypoints": wps,
            "drone": {"profile": "quad-1kg", **LEVEL_RANGES[levels]},
        }
    )


def _rss_mb(field: str) -> float:
    """A memory figure (MB) from /proc/self/status (``VmRSS`` or ``VmHWM``); the process's
    peak from getrusage where /proc is missing."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _reset_peak() -> bool:
    """Reset the process's peak resident memory (Linux); whether it worked."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        return False
    return True


def child(n: int, method: str, limit_s: float, levels: int, path: str = "") -> dict[str, Any]:
    """Run one case in this process and return its figures (on the problem file ``path``
    when given, else on a random instance of ``n`` waypoints)."""
    import uavplan

    problem = uavplan.load_problem(path) if path else instance(n, 0, levels)
    warm = instance(min(problem.n, 8), 1, levels)
    uavplan.solve(warm, method, time_limit_s=limit_s)
    if method in ("exact", "auto"):  # past 15 waypoints exact starts from ils's plan
        uavplan.solve(warm, "ils", time_limit_s=limit_s)
    before = _rss_mb("VmRSS")
    reset = _reset_peak()
    t0 = time.perf_counter()
    plan = uavplan.solve(problem, method, time_limit_s=limit_s)
    wall = time.perf_counter() - t0
    return {
        "wall_s": wall,
        "status": str(plan.stats.get("status", "")),
        "feasible": plan.feasible,
        "peak_mb": _rss_mb("VmHWM") if reset else _rss_mb("peak"),
        "before_mb": before,
        "n": problem.n,
    }


def cases(args: argparse.Namespace) -> list[tuple[bool, int, str, float, int]]:
    """(pure Python, n, method, limit s, levels) for every case asked for."""
    out = []
    for n in args.sizes:
        for method in args.methods:
            if n > MAX_N.get(method, n):
                continue
            for limit in args.limits:
                for levels in args.levels:
                    if levels != 11 and method != "exact":
                        continue
                    out.append((False, n, method, limit, levels))
    if args.pure:
        for n, method in ((14, "exact"), (14, "auto"), (1000, "greedy"), (1000, "anneal")):
            for limit in args.limits:
                out.append((True, n, method, limit, 11))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="9,20,100,1000,3000,5000")
    ap.add_argument("--methods", default="greedy,anneal,exact,brute,auto")
    ap.add_argument("--limits", default="0.5,1")
    ap.add_argument("--levels", default="11,61", help="speed level counts (11, 61)")
    ap.add_argument("--no-pure", dest="pure", action="store_false", help="skip pure Python")
    ap.add_argument(
        "--files", nargs="*", default=[], help="problem files to run instead of random instances"
    )
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        n, method, limit, levels, path = args.child.split(",", 4)
        print(json.dumps(child(int(n), method, float(limit), int(levels), path)))
        return
    args.sizes = [int(s) for s in args.sizes.split(",")]
    args.methods = args.methods.split(",")
    args.limits = [float(s) for s in args.limits.split(",")]
    args.levels = [int(s) for s in args.levels.split(",")]
    from rich.progress import track

    rows = []
    todo = [(*c, "") for c in cases(args)] if not args.files else []
    for path in args.files:  # each file with each method and limit, at its own levels
        for method in args.methods:
            for limit in args.limits:
                todo.append((False, 0, method, limit, 11, path))
    for pure, n, method, limit, levels, path in track(todo, description="cases", transient=True):
        env = dict(os.environ)
        if pure:
            env["UAVPLAN_PURE_PYTHON"] = "1"
        res = subprocess.run(
            [sys.executable, __file__, "--child", f"{n},{method},{limit},{levels},{path}"],
            capture_output=True,
            text=True,
            env=env,
            check=False,
        )
        if res.returncode != 0:
            print(f"case {n} {method} {limit}: failed\n{res.stderr}", file=sys.stderr)
            continue
        r = json.loads(res.stdout.splitlines()[-1])
        rows.append((pure, r["n"], levels, method, limit, r, Path(path).stem if path else ""))
    head = (
        f"{'mode':>6} {'n':>5} {'levels':>6} {'method':>7} {'T s':>5} {'wall s':>7}"
        f" {'over s':>7} {'status':>11} {'peak MB':>8} {'before MB':>9} {'file'}"
    )
    print(head)
    worst = -np.inf
    for pure, n, levels, method, limit, r, name in rows:
        over = r["wall_s"] - limit
        worst = max(worst, over)
        print(
            f"{'pure' if pure else 'numba':>6} {n:>5} {levels:>6} {method:>7} {limit:>5g}"
            f" {r['wall_s']:>7.3f} {over:>+7.3f} {r['status']:>11} {r['peak_mb']:>8.0f}"
            f" {r['before_mb']:>9.0f} {name}" + ("" if r["feasible"] else "  INFEASIBLE")
        )
    print(f"largest overrun: {worst:+.3f} s (target: at most +0.2 s)")


if __name__ == "__main__":
    main()
