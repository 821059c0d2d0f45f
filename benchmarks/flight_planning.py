"""Planning with the flight model against planning under l / V and repairing: the paper suite.

For every instance in benchmarks/paper (n = 5..10) and each autopilot (ArduCopter, PX4; the
shipped fits, 30 m altitude, 2 s least hold), two plans of the same flight-timed problem:

- **repaired**: solved under the paper's cruise timing (``l / V``) and judged in flight,
  re-solved with a reduced budget while it does not fit
  (:func:`uavplan.flight.planning.judge_repaired`; how the routing baselines are run);
- **flight**: solved with the flight model itself (``uavplan.solve`` on the flight-timed
  problem; ``exact`` proves its optimum under it).

Prints per size and firmware the deadlines each meets in flight, the plans where planning
with the flight model meets more (or fewer), and the median solve time (ms). Every plan is
feasible in flight; the script checks it.

Run: ``python3 benchmarks/flight_planning.py [--method exact] [--sizes 5,6,7,8,9,10]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections import defaultdict
from pathlib import Path

from rich.progress import track

import uavplan
from uavplan.flight.planning import judge_repaired, with_timing

SUITE = Path(__file__).resolve().parent / "paper"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="exact")
    ap.add_argument("--time-limit", type=float, default=60.0, help="seconds per solve")
    ap.add_argument("--sizes", default="5,6,7,8,9,10")
    ap.add_argument("--firmwares", default="ardupilot,px4")
    args = ap.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    paths = [p for n in sizes for p in sorted((SUITE / f"n{n:02d}").glob("*.json"))]
    firmwares = args.firmwares.split(",")
    acc: dict[tuple[int, str], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    opts = {"time_limit_s": args.time_limit, "seed": 0}
    for path in track(paths, f"{args.method}: repaired and flight-timed plans"):
        base = uavplan.load_problem(path)
        for fw in firmwares:
            problem = with_timing(base, "flight", fw)
            t0 = time.perf_counter()
            repaired = judge_repaired(problem, lambda p: uavplan.solve(p, args.method, **opts))
            t1 = time.perf_counter()
            flown = uavplan.solve(problem, args.method, **opts)
            t2 = time.perf_counter()
            if not (repaired.feasible and flown.feasible):
                raise SystemExit(f"{path.name} {fw}: a plan infeasible in flight")
            row = acc[(problem.n, fw)]
            row["plans"].append(1)
            row["repaired_met"].append(repaired.met)
            row["flight_met"].append(flown.met)
            row["more"].append(int(flown.met > repaired.met))
            row["fewer"].append(int(flown.met < repaired.met))
            row["optimal"].append(int(flown.optimal))
            row["repaired_ms"].append((t1 - t0) * 1e3)
            row["flight_ms"].append((t2 - t1) * 1e3)
    head = (
        f"{'n':>3s} {'firmware':9s} {'plans':>5s} {'met, repaired':>13s} {'met, flight':>11s}"
        f" {'more':>4s} {'fewer':>5s} {'proven':>6s} {'ms repaired':>11s} {'ms flight':>9s}"
    )
    print(f"method {args.method}; deadlines met in flight")
    print(head)
    totals: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for (n, fw), row in sorted(acc.items()):
        _print(str(n), fw, row)
        for k, v in row.items():
            totals[fw][k] += v
    for fw, row in totals.items():
        _print("all", fw, row)


def _print(n: str, fw: str, row: dict[str, list[float]]) -> None:
    print(
        f"{n:>3s} {fw:9s} {len(row['plans']):5d} {sum(row['repaired_met']):13.0f}"
        f" {sum(row['flight_met']):11.0f} {sum(row['more']):4.0f} {sum(row['fewer']):5.0f}"
        f" {sum(row['optimal']):6.0f} {statistics.median(row['repaired_ms']):11.1f}"
        f" {statistics.median(row['flight_ms']):9.1f}"
    )


if __name__ == "__main__":
    main()
