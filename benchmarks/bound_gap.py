"""How tight the bounded exact kernel's completion bounds are along proven optima.

For each instance of the chosen sizes, exact proves the optimum (or the instance is left out
when the time limit stops it first), and at every stop of the optimal plan the script
computes the bounds the kernel applies at that state (visited set S, waypoint j), with
:func:`~uavplan.solvers._kernels.exact_bounded_tables.group_bounds` and
:func:`~uavplan.solvers._kernels.exact_bounded_tables.state_bounds`, the same functions the
kernel composes:

- energy: the least energy (Wh) of the k further stops the plan still makes, and the way
  home (``cum_wh[k]``), against the energy (Wh) the plan really spends after the stop;
- misses: the most unvisited waypoints a completion can still reach by their deadlines
  (the smaller of Moore and Hodgson's rule,
  :func:`~uavplan.solvers._kernels.exact_bounded_tables.on_time_most`, and the conflict
  bound, :func:`~uavplan.solvers._kernels.exact_bounded_tables.conflict_reach`), against how
  many the plan meets after the stop.

A label is dropped only when these bounds show it cannot beat the best plan, so the ratio of
the energy bound to the real figure (1 = exact) and the surplus of reachable deadlines over
those met say how much of the state space the bounds leave to enumerate. Printed per
instance: stops, the energy ratio (smallest, median), the surplus of reachable deadlines
(largest, median) and the speeds flown (all the top level on the scaling suite with
quad-1kg, where the fastest level is also the cheapest per metre).

Run: ``python3 benchmarks/bound_gap.py --suite scaling --sizes 15,20,25``
(``--time-limit 60``; ``--steps`` prints every stop of every instance).
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent


def walk(path: Path, limit: float, steps: bool) -> str | None:
    """The row of one instance (None when exact does not prove it within ``limit`` s)."""
    from uavplan.problem import problem_from_dict
    from uavplan.solvers import exact
    from uavplan.solvers._kernels.exact_bounded import problem_bounds
    from uavplan.solvers._kernels.exact_bounded_tables import (
        SCRATCH_ROWS,
        cached_light,
        conflict_reach,
        group_bounds,
        int_dict,
        on_time_most,
        state_bounds,
    )
    from uavplan.solvers.base import arrays

    problem = problem_from_dict(json.loads(path.read_text()))
    plan = exact.solve(problem, time_limit_s=limit)
    if not plan.optimal or not plan.order:
        return None
    a = arrays(problem)
    kind, p, dist, pay, dl, sv, levels, mtom, m0 = a[:9]
    n = problem.n
    fixed = problem_bounds(kind, p, dist, pay, dl, sv, levels, mtom, m0)
    index = {w.id: i for i, w in enumerate(problem.waypoints)}
    ratios: list[float] = []
    surplus: list[int] = []
    spent = 0.0
    sp = 0
    visited = len(plan.order)
    for i, wid in enumerate(plan.order):
        leg = plan.legs[i]
        spent += leg.energy_wh + leg.hover_energy_wh
        node = index[wid] + 1
        s = sp | (1 << (node - 1))
        rows = np.zeros((SCRATCH_ROWS, 2 * n + 4))
        group_bounds(sp, dist, sv, fixed[1], fixed[9], fixed[10], rows)
        light = cached_light(
            int_dict(), np.zeros((4, 7)), s, kind, p, pay, levels, mtom, m0, fixed,
            np.zeros(8), np.empty(levels.size),
        )  # fmt: skip
        nu = state_bounds(s, node, dist, pay, dl, sv, fixed, light, rows)
        t = plan.legs[i + 1].depart_s  # the label's time: the next departure
        reach = on_time_most(t, nu, rows[0], rows[1], rows[2], rows[4])
        reach = min(reach, conflict_reach(t, s, node, nu, dist, dl, fixed, rows))
        met_after = sum(st.met for st in plan.stops[i + 1 :])
        k = visited - i - 1
        real = plan.energy_wh - spent
        if k > 0:
            ratios.append(rows[3, k] / real)
        surplus.append(reach - met_after)
        if steps:
            bound = rows[3, k] if k > 0 else 0.0
            print(
                f"  stop {i + 1:>2} {wid:>6}: {k:>2} further, energy bound {bound:7.3f} Wh"
                f" of {real:7.3f} Wh, {reach:>2} deadlines reachable, {met_after:>2} met"
            )
        sp = s
    speeds = sorted({round(v, 2) for v in plan.speeds_ms})
    low, mid = (min(ratios), statistics.median(ratios)) if ratios else (1.0, 1.0)
    return (
        f"{path.parent.name}/{path.stem:<14} {visited:>3}/{n:<3} {low:>6.3f} {mid:>6.3f}"
        f" {max(surplus):>5} {statistics.median(surplus):>6.1f}  {speeds}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--suite", default="scaling")
    ap.add_argument("--sizes", default="15,20")
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--steps", action="store_true")
    args = ap.parse_args()
    print(f"{'instance':<20} {'stops':>7} {'E min':>6} {'E med':>6} {'reach+':>5}"
          f" {'median':>6}  speeds (m/s)")  # fmt: skip
    for n in (int(x) for x in args.sizes.split(",")):
        folder = ROOT / args.suite / (f"n{n:02d}" if args.suite == "paper" else f"n{n:03d}")
        for path in sorted(folder.glob("*.json")):
            row = walk(path, args.time_limit, args.steps)
            print(row if row else f"{folder.name}/{path.stem:<14} not proven", flush=True)


if __name__ == "__main__":
    main()
