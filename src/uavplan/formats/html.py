"""One self-contained HTML page of a plan, drawn with plotly (the ``html`` extra).

The page embeds plotly.js (shipped inside the plotly wheel), so it shows the route and the
charts offline; only the OpenStreetMap tiles under a WGS84 route come from the network, and
without them the route still draws. Left: the route on a metric canvas (metres east and
north of the depot) with the map tiles beneath for WGS84 problems; stops coloured by
application, met as filled circles and missed as crosses, skipped waypoints hollow grey, each
leg labelled with its planned speed. Right: carried mass and remaining battery energy over
time, and each stop's arrival against its deadline.

Every stop marker belongs to a trace whose ``meta`` is ``"stop"`` (skipped waypoints:
``"skipped"``), which is what the browser test counts.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

from uavplan.formats import require
from uavplan.formats.picture import (
    MET_COLOUR,
    MISSED_COLOUR,
    TILE_ATTRIBUTION,
    Picture,
    Tile,
    build,
    tiles,
)
from uavplan.schedule import Plan

PLOT_DIV_ID = "uavplan-plan"
"""The id of the page's plot element."""


AddScatter = Callable[..., None]
"""``add(row, col, **scatter)``: one ``go.Scatter`` trace into a subplot of the figure."""


def figure(plan: Plan, *, show_tiles: bool = True) -> Any:
    """The plotly Figure of ``plan`` (route, mass, energy, deadlines)."""
    go = require("plotly.graph_objects", "html")
    subplots = require("plotly.subplots", "html")
    pic = build(plan)
    fig = subplots.make_subplots(
        rows=3,
        cols=2,
        column_widths=[0.58, 0.42],
        specs=[[{"rowspan": 3}, {}], [None, {}], [None, {}]],
        subplot_titles=(
            "route (m east / north of the depot)",
            "carried mass",
            "remaining battery energy",
            "arrival (●) against deadline (—)",
        ),
        horizontal_spacing=0.08,
        vertical_spacing=0.14,
    )

    def add(row: int, col: int, **scatter: Any) -> None:
        fig.add_trace(go.Scatter(**scatter), row=row, col=col)

    _route(add, plan, pic)
    fig.update_xaxes(title_text="east (m)", row=1, col=1)
    fig.update_yaxes(title_text="north (m)", scaleanchor="x", scaleratio=1, row=1, col=1)
    _series(add, plan, pic)
    for row, x_title, y_title in ((1, "time (s)", "kg"), (2, "time (s)", "Wh")):
        fig.update_xaxes(title_text=x_title, row=row, col=2)
        fig.update_yaxes(title_text=y_title, row=row, col=2)
    fig.update_yaxes(title_text="s after departure", row=3, col=2)
    images: list[dict[str, Any]] = []
    annotations: list[dict[str, Any]] = []
    if show_tiles and pic.geographic:
        images = [_tile_image(t) for t in tiles(plan)]
        annotations.append(
            {
                "text": f"map tiles {TILE_ATTRIBUTION}",
                "xref": "paper",
                "yref": "paper",
                "x": 0.0,
                "y": -0.07,
                "showarrow": False,
                "font": {"size": 10, "color": "#555"},
                "xanchor": "left",
            }
        )
    if images:
        xs = [v[0] for v in pic.positions.values()]
        ys = [v[1] for v in pic.positions.values()]
        pad = 0.12 * max(max(xs) - min(xs), max(ys) - min(ys), 100.0)
        fig.update_xaxes(range=[min(xs) - pad, max(xs) + pad], row=1, col=1)
        fig.update_yaxes(range=[min(ys) - pad, max(ys) + pad], row=1, col=1)
    fig.update_layout(
        title={"text": pic.title},
        height=760,
        width=1400,
        images=images,
        legend={"orientation": "h", "y": -0.1, "x": 0.0},
        plot_bgcolor="#f4f4f4",
        margin={"l": 60, "r": 30, "t": 80, "b": 90},
    )
    for a in annotations:
        fig.add_annotation(**a)
    return fig


def _route(add: AddScatter, plan: Plan, pic: Picture) -> None:
    """The left panel: legs with speed labels at their midpoints, the depot, the stops by
    application (met or missed) and the skipped waypoints."""
    pos = pic.positions
    lx: list[float | None] = []
    ly: list[float | None] = []
    mx: list[float] = []
    my: list[float] = []
    labels: list[str] = []
    hover: list[str] = []
    for leg in plan.legs:
        (x0, y0), (x1, y1) = pos[leg.from_id], pos[leg.to_id]
        lx += [x0, x1, None]
        ly += [y0, y1, None]
        mx.append((x0 + x1) / 2)
        my.append((y0 + y1) / 2)
        labels.append(f"{leg.speed_ms:g} m/s")
        hover.append(
            f"{leg.from_id} → {leg.to_id}: {leg.speed_ms:g} m/s, {leg.distance_m:.0f} m,"
            f" {leg.mass_kg:.3f} kg, {leg.energy_wh:.3f} Wh"
        )
    route = functools.partial(add, 1, 1)
    route(
        x=lx,
        y=ly,
        mode="lines",
        line={"color": "#444", "width": 2},
        name="route",
        hoverinfo="skip",
        meta="route",
    )
    route(
        x=mx,
        y=my,
        mode="text",
        text=labels,
        hovertext=hover,
        hoverinfo="text",
        textfont={"size": 11, "color": "#111"},
        name="leg speeds",
        showlegend=False,
        meta="leg-label",
    )
    route(
        x=[pos["depot"][0]],
        y=[pos["depot"][1]],
        mode="markers",
        marker={"symbol": "square", "size": 14, "color": "black"},
        name="depot",
        hovertext=["depot"],
        meta="depot",
    )
    stops_by_app: dict[str, list[int]] = {}
    for k, s in enumerate(plan.stops):
        stops_by_app.setdefault(s.app, []).append(k)
    for app_name, ks in stops_by_app.items():
        ss = [plan.stops[k] for k in ks]
        route(
            x=[pos[s.id][0] for s in ss],
            y=[pos[s.id][1] for s in ss],
            mode="markers+text",
            text=[f"{k + 1}. {s.id}" for k, s in zip(ks, ss, strict=True)],
            textposition="top center",
            marker={
                "size": 13,
                "color": pic.app_colour[app_name],
                "symbol": ["circle" if s.met else "x" for s in ss],
                "line": {"width": 1, "color": "white"},
            },
            hovertext=[
                f"{s.id} ({s.app}): arrive {s.arrive_s:.0f} s, deadline"
                f" {s.deadline_s:.0f} s, {'met' if s.met else 'MISSED'},"
                f" payload {s.payload_kg:g} kg"
                for s in ss
            ],
            hoverinfo="text",
            name=f"{app_name} (● met, ✕ missed)",
            meta="stop",
        )
    if plan.skipped:
        wps = {w.id: w for w in plan.problem.waypoints}
        route(
            x=[pos[i][0] for i in plan.skipped],
            y=[pos[i][1] for i in plan.skipped],
            mode="markers+text",
            text=list(plan.skipped),
            textposition="bottom center",
            marker={
                "size": 11,
                "color": "rgba(0,0,0,0)",
                "line": {"width": 2, "color": "#888"},
            },
            hovertext=[f"{i} ({wps[i].app}): skipped" for i in plan.skipped],
            hoverinfo="text",
            name="skipped (missed)",
            meta="skipped",
        )


def _series(add: AddScatter, plan: Plan, pic: Picture) -> None:
    """The right panels: carried mass and remaining energy (reserve dashed) over time, and
    each stop's arrival against its deadline."""

    def line(row: int, x: Any, y: Any, name: str, style: dict[str, str], meta: str) -> None:
        add(row, 2, x=x, y=y, mode="lines", name=name, line=style, showlegend=False, meta=meta)

    line(1, pic.mass_t_s, pic.mass_kg, "mass", {"color": "#8c564b"}, "mass")
    line(2, pic.energy_t_s, pic.remaining_wh, "remaining energy", {"color": "#1f77b4"}, "energy")
    if pic.energy_t_s:
        reserve = {"dash": "dash", "color": "#d62728"}
        line(2, [0, pic.energy_t_s[-1]], [pic.reserve_wh] * 2, "reserve", reserve, "reserve")
    ids = [s.id for s in plan.stops]
    deadline_marker: dict[str, Any] = {
        "symbol": "line-ew-open",
        "size": 18,
        "color": "#333",
        "line": {"width": 3, "color": "#333"},
    }
    arrival_marker: dict[str, Any] = {
        "size": 10,
        "color": [MET_COLOUR if s.met else MISSED_COLOUR for s in plan.stops],
    }
    for name, times, marker in (
        ("deadline", [s.deadline_s for s in plan.stops], deadline_marker),
        ("arrival", [s.arrive_s for s in plan.stops], arrival_marker),
    ):
        add(
            3,
            2,
            x=ids,
            y=times,
            mode="markers",
            marker=marker,
            name=name,
            showlegend=False,
            meta=name,
        )


def _tile_image(t: Tile) -> dict[str, Any]:
    """A map tile as a layout image under the route (axes in metres)."""
    return {
        "source": t.url,
        "xref": "x",
        "yref": "y",
        "x": t.west_m,
        "y": t.north_m,
        "sizex": t.east_m - t.west_m,
        "sizey": t.north_m - t.south_m,
        "sizing": "stretch",
        "layer": "below",
        "opacity": 0.8,
    }


def to_html(plan: Plan, *, show_tiles: bool = True) -> str:
    """The whole page: plotly.js inlined, no script fetched from the network."""
    fig = figure(plan, show_tiles=show_tiles)
    page: str = fig.to_html(
        include_plotlyjs=True,
        full_html=True,
        div_id=PLOT_DIV_ID,
        include_mathjax=False,
        config={"displaylogo": False},
    )
    return page
