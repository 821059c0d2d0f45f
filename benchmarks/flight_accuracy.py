"""Flight-model accuracy on the SITL flights in tests/data/sitl (14 ArduCopter, 1 PX4).

Prints, per flight, the stops' median |error| of predicted against flown arrival, the worst
stop (s and %, against its bound max(3 %, 2 s)), the corners flown through, the landing
error, and whether the flight meets the bounds; first with the shipped fit
(``src/uavplan/flight/data/*.json``, fitted to these same flights), then leave-one-out
(each ArduCopter flight predicted with quantities fitted to the other thirteen).
``--png PATH`` also plots predicted against flown arrivals.

Run: ``python3 benchmarks/flight_accuracy.py [--png docs/figures/flight-accuracy.png]``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from uavplan.flight.accuracy import (
    BOUNDS,
    FlightAccuracy,
    evaluate,
    leave_one_out,
    pooled,
    stop_bound_s,
)
from uavplan.flight.fit import load_flight
from uavplan.flight.shipped import shipped_fit

SITL = Path(__file__).resolve().parent.parent / "tests" / "data" / "sitl"


def table(accs: list[FlightAccuracy], title: str) -> None:
    print(f"\n{title}")
    print(
        f"{'flight':28s} {'fw':9s} {'stops':>5s} {'median %':>8s} {'worst s':>8s}"
        f" {'worst %':>7s} {'bound s':>7s} {'corners':>7s} {'corner med %':>12s}"
        f" {'landing s':>9s}  ok"
    )
    for a in accs:
        w = a.worst_stop
        land = a.landing
        corner = (
            sorted(abs(r.error_pct) for r in a.corners)[len(a.corners) // 2]
            if a.corners
            else math.nan
        )
        print(
            f"{a.name:28s} {a.firmware:9s} {len(a.stops):5d} {a.median_abs_pct:8.2f}"
            f" {w.error_s if w else math.nan:+8.1f} {w.error_pct if w else math.nan:+7.2f}"
            f" {stop_bound_s(w.flown_s) if w else math.nan:7.1f} {len(a.corners):7d}"
            f" {corner:12.2f} {land.error_s if land else math.nan:+9.1f}"
            f"  {'yes' if a.passes else 'NO'}"
        )
    p = pooled(accs)
    print(
        f"{'all':28s} {'':9s} {int(p['stops']):5d} {p['median_abs_pct']:8.2f}"
        f" {p['worst_s']:8.1f} {p['worst_pct']:7.2f} {'':7s} {int(p['corners']):7d}"
        f" {p['corner_median_abs_pct']:12.2f} {p['landing_worst_s']:9.1f}"
        f"  {sum(a.passes for a in accs)}/{len(accs)}"
    )


def plot(accs: list[FlightAccuracy], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ex) = plt.subplots(1, 2, figsize=(11, 4.6))
    for fw, marker in (("ardupilot", "o"), ("px4", "s")):
        st = [r for a in accs if a.firmware == fw for r in a.stops]
        co = [r for a in accs if a.firmware == fw for r in a.corners]
        la = [a.landing for a in accs if a.firmware == fw and a.landing is not None]
        ax.scatter(
            [r.flown_s for r in st],
            [r.predicted_s for r in st],
            s=14,
            marker=marker,
            label=f"{fw} stops",
        )
        if co:
            ax.scatter(
                [r.flown_s for r in co],
                [r.predicted_s for r in co],
                s=14,
                marker=marker,
                facecolors="none",
                edgecolors="gray",
                label=f"{fw} corners",
            )
        ax.scatter(
            [r.flown_s for r in la],
            [r.predicted_s for r in la],
            s=30,
            marker="x",
            label=f"{fw} landing",
        )
        ex.scatter(
            [r.flown_s for r in st],
            [r.error_s for r in st],
            s=14,
            marker=marker,
            label=f"{fw} stops",
        )
        ex.scatter(
            [r.flown_s for r in la],
            [r.error_s for r in la],
            s=30,
            marker="x",
            label=f"{fw} landing",
        )
    top = max(r.flown_s for a in accs for r in a.rows) * 1.03
    ax.plot([0, top], [0, top], "k-", lw=0.6)
    ax.set_xlabel("flown arrival (s from lift-off)")
    ax.set_ylabel("predicted arrival (s)")
    ax.set_title("Flight model against SITL flights")
    ax.legend(fontsize=7)
    xs = [0.0, top]
    ex.plot(xs, [max(0.03 * x, 2.0) for x in xs], "k--", lw=0.6, label="bound max(3 %, 2 s)")
    ex.plot(xs, [-max(0.03 * x, 2.0) for x in xs], "k--", lw=0.6)
    ex.axhline(0, color="k", lw=0.5)
    ex.set_xlabel("flown arrival (s from lift-off)")
    ex.set_ylabel("predicted - flown (s)")
    ex.set_ylim(-12, 12)
    ex.set_title("Error per stop")
    ex.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"\nwrote {path}")


def cruise_plans(paths: list[Path], accs: list[FlightAccuracy]) -> None:
    """The l/V plans behind the delivery flights against the same flights."""
    print("\nl/V (cruise-timed) plans against the flights: arrival at each stop")
    print(
        f"{'flight':28s} {'fw':9s} {'stops':>5s} {'plan late by (s): first':>24s} {'last':>6s}"
        f" {'median %':>8s} {'model median %':>14s}"
    )
    for path, a in zip(paths, accs, strict=True):
        plan_path = path.with_name(path.name.replace(".csv.gz", ".plan.json"))
        if not plan_path.is_file():
            continue
        planned = [s["arrive_s"] for s in json.loads(plan_path.read_text())["stops"]]
        flown = [r.flown_s for r in a.stops if r.event.startswith("waypoint")][: len(planned)]
        late = [f - p for f, p in zip(flown, planned, strict=False)]
        pct = sorted(abs(x) / f * 100 for x, f in zip(late, flown, strict=False))
        print(
            f"{a.name:28s} {a.firmware:9s} {len(late):5d} {late[0]:24.1f} {late[-1]:6.1f}"
            f" {pct[len(pct) // 2]:8.2f} {a.median_abs_pct:14.2f}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--png", type=Path, default=None)
    args = ap.parse_args()
    paths = sorted(SITL.glob("*.csv.gz")) + sorted((SITL / "px4").glob("*.csv.gz"))
    flights = [load_flight(p) for p in paths]
    print(
        f"bounds: median |error| <= {BOUNDS['median_abs_pct']:g} % per flight, every stop within"
        f" max({BOUNDS['stop_pct']:g} %, {BOUNDS['stop_s']:g} s), landing within"
        f" {BOUNDS['landing_s']:g} s"
    )
    fitted = {fw: shipped_fit(fw) for fw in ("ardupilot", "px4")}
    accs = evaluate(flights, fitted)
    table(accs, "shipped fit (fitted to these flights)")
    cruise_plans(paths, accs)
    loo = [a for a in leave_one_out(flights) if a is not None]
    table(loo, "leave-one-out (ArduCopter: fitted to the other 13 flights)")
    if args.png is not None:
        plot(accs, args.png)


if __name__ == "__main__":
    main()
