"""The route and charts of a plan as a PNG, drawn with matplotlib (the ``plot`` extra), for
papers and reports. Same content as the HTML page, on a metric canvas (no map tiles: the
picture is made offline)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from uavplan.formats import require
from uavplan.formats.picture import MET_COLOUR, MISSED_COLOUR, build
from uavplan.schedule import Plan


def draw(plan: Plan) -> Any:
    """A matplotlib Figure of ``plan``: route left; mass, energy and deadlines right."""
    require("matplotlib", "plot")
    from matplotlib.figure import Figure

    pic = build(plan)
    fig = Figure(figsize=(13, 7), dpi=110, layout="constrained")
    grid = fig.add_gridspec(3, 2, width_ratios=[1.35, 1])
    ax = fig.add_subplot(grid[:, 0])
    pos = pic.positions
    for leg in plan.legs:
        (x0, y0), (x1, y1) = pos[leg.from_id], pos[leg.to_id]
        ax.plot([x0, x1], [y0, y1], color="#444", lw=1.5, zorder=1)
        ax.annotate(
            f"{leg.speed_ms:g} m/s",
            ((x0 + x1) / 2, (y0 + y1) / 2),
            fontsize=8,
            ha="center",
            va="center",
            color="#111",
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.7},
        )
    ax.scatter(
        [pos["depot"][0]], [pos["depot"][1]], marker="s", s=90, c="black", label="depot", zorder=3
    )
    seen: set[str] = set()
    for k, s in enumerate(plan.stops, start=1):
        x, y = pos[s.id]
        label = s.app if s.app not in seen else None
        seen.add(s.app)
        ax.scatter(
            [x],
            [y],
            marker="o" if s.met else "X",
            s=80,
            c=pic.app_colour[s.app],
            edgecolors="white",
            linewidths=0.8,
            label=label,
            zorder=3,
        )
        ax.annotate(
            f"{k}. {s.id}",
            (x, y),
            textcoords="offset points",
            xytext=(0, 7),
            ha="center",
            fontsize=8,
        )
    for i in plan.skipped:
        x, y = pos[i]
        ax.scatter(
            [x],
            [y],
            marker="o",
            s=60,
            facecolors="none",
            edgecolors="#888",
            label="skipped" if i == plan.skipped[0] else None,
            zorder=2,
        )
        ax.annotate(
            i,
            (x, y),
            textcoords="offset points",
            xytext=(0, -12),
            ha="center",
            fontsize=8,
            color="#666",
        )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east of the depot (m)")
    ax.set_ylabel("north of the depot (m)")
    ax.set_title("route (o met, x missed)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    am = fig.add_subplot(grid[0, 1])
    am.plot(pic.mass_t_s, pic.mass_kg, color="#8c564b")
    am.set_ylabel("carried mass (kg)")
    am.set_xlabel("time (s)")
    ae = fig.add_subplot(grid[1, 1])
    ae.plot(pic.energy_t_s, pic.remaining_wh, color="#1f77b4", label="remaining")
    ae.axhline(pic.reserve_wh, color="#d62728", ls="--", lw=1, label="reserve")
    ae.set_ylabel("battery (Wh)")
    ae.set_xlabel("time (s)")
    ae.legend(fontsize=8)
    ad = fig.add_subplot(grid[2, 1])
    ids = [s.id for s in plan.stops]
    xs = list(range(len(ids)))
    ad.scatter(
        xs, [s.deadline_s for s in plan.stops], marker="_", s=300, c="#333", label="deadline"
    )
    ad.scatter(
        xs,
        [s.arrive_s for s in plan.stops],
        marker="o",
        s=30,
        c=[MET_COLOUR if s.met else MISSED_COLOUR for s in plan.stops],
        label="arrival",
    )
    ad.set_xticks(xs, ids, rotation=30, ha="right", fontsize=8)
    ad.set_ylabel("s after departure")
    ad.legend(fontsize=8)
    for a in (am, ae, ad):
        a.grid(alpha=0.3)
    fig.suptitle(pic.title)
    return fig


def write_png(plan: Plan, path: Path) -> None:
    """Draw ``plan`` into a PNG file at ``path`` (written whole or not at all)."""
    fig = draw(plan)
    from uavplan._files import write_atomic
    from uavplan.formats import FormatError

    try:
        write_atomic(path, lambda tmp: fig.savefig(tmp, format="png"))
    except OSError as exc:
        raise FormatError(f"cannot write {path} ({exc.strerror})") from None
