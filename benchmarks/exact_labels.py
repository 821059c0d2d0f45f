"""Exact's labels, time and plan per instance, and how a second run compares with a first.

A change to the exact kernel's bounds must give the same plans while it stores fewer labels
in less time; the medians of ``exact_reach.py`` hide which instances gain and which lose.
This script solves each chosen instance with ``exact.solve`` (default kernel and incumbent,
``--time-limit`` s; every kernel is compiled on a small instance first, so no instance pays
for compilation) and prints one row per instance: the status, the labels stored and
created, the wall time (s) and the objective (misses, skips, energy Wh). With ``--save
FILE`` the rows, with each plan's order and speeds, are also written as JSON lines; with
``--against FILE`` (such a file from an earlier run, of another commit or another build of
the kernel) each row also gives the ratios of labels stored and time to that run's, and
whether the plan is the same (same order, speeds and objective). ``--threads N`` gives
exact N threads for the layers it grows in parts (from n = 16; by default the processors
the process may use): ``--threads 1 --save one.jsonl``, then ``--threads 2 --against
one.jsonl`` measures what the threads give, with the same labels and plans.

Run: ``python3 benchmarks/exact_labels.py --sizes 25 --save before.jsonl``, then, with
the kernel changed, ``python3 benchmarks/exact_labels.py --sizes 25 --against
before.jsonl`` (``--suite paper``; ``--only pickup_M_C2,service_M_C2`` for some
instances of each size).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent


def size_list(text: str) -> list[int]:
    """The sizes n of a ``--sizes`` value such as ``"25,30"`` (else one line, exit 2)."""
    try:
        return [int(x) for x in text.split(",")]
    except ValueError:
        raise SystemExit(f"--sizes: not a comma-separated list of integers: {text!r}") from None


def instances(suite: str, sizes: list[int], only: set[str]) -> list[Path]:
    """The instance files of ``suite`` at ``sizes`` (all, or those named in ``only``)."""
    files: list[Path] = []
    for n in sizes:
        folder = ROOT / suite / (f"n{n:02d}" if suite == "paper" else f"n{n:03d}")
        found = sorted(folder.glob("*.json"))
        if not found:
            raise SystemExit(f"--sizes: no instances in {folder}")
        files += [f for f in found if not only or f.stem in only]
    if not files:
        raise SystemExit("--only: no instance of those sizes has such a name")
    return files


def solve_row(path: Path, limit: float, threads: int | None = None) -> dict[str, Any]:
    """One instance's row: its name, exact's status, labels, wall time (s) and plan
    (``threads`` for exact's layers in parts, by default exact's own)."""
    from uavplan.problem import problem_from_dict
    from uavplan.solvers import exact

    problem = problem_from_dict(json.loads(path.read_text()))
    t0 = time.perf_counter()
    plan = exact.solve(problem, time_limit_s=limit, threads=threads)
    wall = time.perf_counter() - t0
    return {
        "instance": f"{path.parent.name}/{path.stem}",
        "status": plan.stats.get("status", ""),
        "labels_stored": int(plan.stats.get("labels_stored", 0)),
        "labels_created": int(plan.stats.get("labels_created", 0)),
        "wall_s": wall,
        "missed": plan.missed,
        "skipped": len(plan.skipped),
        "energy_wh": plan.energy_wh,
        "order": list(plan.order),
        "speeds_ms": list(plan.speeds_ms),
    }


def same_plan(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two rows hold the same plan: order, speeds and objective, bit for bit."""
    keys = ("order", "speeds_ms", "missed", "skipped", "energy_wh")
    return all(a[k] == b[k] for k in keys)


def compare(row: dict[str, Any], before: dict[str, Any] | None) -> str:
    """The comparison columns of ``row`` against ``before`` (empty without one)."""
    if before is None:
        return ""
    stored = row["labels_stored"] / max(before["labels_stored"], 1)
    wall = row["wall_s"] / max(before["wall_s"], 1e-9)
    plan = "same plan" if same_plan(row, before) else "PLAN DIFFERS"
    return f"  x{stored:.2f} labels  x{wall:.2f} time  {plan}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--suite", choices=("paper", "scaling"), default="scaling")
    ap.add_argument("--sizes", default="20,25", help="Comma-separated sizes n.")
    ap.add_argument("--only", default="", help="Comma-separated instance names.")
    ap.add_argument("--time-limit", type=float, default=60.0, help="Seconds per solve.")
    ap.add_argument("--save", type=Path, help="Write the rows here as JSON lines.")
    ap.add_argument("--against", type=Path, help="Rows of an earlier run to compare with.")
    ap.add_argument(
        "--threads", type=int, help="Threads for exact's layers (default: exact's own)."
    )
    args = ap.parse_args()
    if args.time_limit <= 0:
        raise SystemExit("--time-limit: must be > 0")
    if args.threads is not None and not 1 <= args.threads <= 64:
        raise SystemExit("--threads: must be in [1, 64]")
    files = instances(args.suite, size_list(args.sizes), {s for s in args.only.split(",") if s})
    earlier: dict[str, dict[str, Any]] = {}
    if args.against is not None:
        if not args.against.is_file():
            raise SystemExit(f"--against: no such file: {args.against}")
        for line in args.against.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                earlier[r["instance"]] = r
    from uavplan.problem import problem_from_dict
    from uavplan.solvers import exact

    warm = problem_from_dict(json.loads((ROOT / "paper" / "n05" / "M_A1.json").read_text()))
    exact.solve(warm)  # compiles the kernels, greedy and ils before any timed solve
    exact.solve(problem_from_dict(json.loads((ROOT / "paper" / "n10" / "M_A1.json").read_text())))
    big = problem_from_dict(json.loads((ROOT / "scaling" / "n020" / "base_M_A1.json").read_text()))
    exact.solve(big, threads=args.threads)  # and the layers in parts
    rows = []
    for f in files:
        row = solve_row(f, args.time_limit, args.threads)
        rows.append(row)
        print(
            f"{row['instance']:<22} {row['status']:<10} {row['labels_stored']:>10} stored"
            f" {row['labels_created']:>11} created {row['wall_s']:>8.3f} s"
            f"  {row['missed']} missed {row['skipped']} skipped {row['energy_wh']:.6f} Wh"
            f"{compare(row, earlier.get(row['instance']))}",
            flush=True,
        )
    if args.save is not None:
        args.save.write_text("".join(json.dumps(r) + "\n" for r in rows))


if __name__ == "__main__":
    main()
