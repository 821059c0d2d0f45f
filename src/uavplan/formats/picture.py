"""What a picture of a plan shows, independent of the drawing library: positions on a metric
canvas, the series of carried mass and remaining battery energy over time, deadlines against
arrivals, and (for WGS84 problems) the map tiles under the route.

Everything is read from the :class:`~uavplan.schedule.Plan` the evaluator built: the mass
series is each leg's ``mass_kg``; the energy series accumulates each leg's ``energy_wh`` over
its flight (constant power, so linear in time) and ``hover_energy_wh`` over the service time
at its destination.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uavplan import geo
from uavplan.schedule import Plan

TILE_URL = "https://tile.openstreetmap.org/{z}/{x}/{y}.png"
"""OpenStreetMap raster tiles; a page shows them when online and draws the route without."""
TILE_ATTRIBUTION = "© OpenStreetMap contributors"
MAX_TILES = 36

APP_COLOURS = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#bcbd22",
    "#7f7f7f",
    "#d62728",
)
"""Colours for applications, in order of first appearance (cycled)."""
MET_COLOUR = "#2ca02c"
MISSED_COLOUR = "#d62728"


@dataclass(frozen=True)
class Tile:
    """One map tile: its URL and its corners on the canvas (metres east/north of the depot)."""

    url: str
    west_m: float
    north_m: float
    east_m: float
    south_m: float


@dataclass(frozen=True)
class Picture:
    """Drawing data of a plan; canvas coordinates are metres east (x) and north (y) of the
    depot, times seconds after departure, masses kg, energies Wh."""

    title: str
    geographic: bool
    positions: dict[str, tuple[float, float]]
    """Canvas position (x_m, y_m) of the depot (key ``depot``) and every waypoint."""
    app_colour: dict[str, str]
    mass_t_s: list[float]
    mass_kg: list[float]
    energy_t_s: list[float]
    remaining_wh: list[float]
    reserve_wh: float


def app_colours(plan: Plan) -> dict[str, str]:
    """Colour per application, in order of first appearance."""
    return {a: APP_COLOURS[i % len(APP_COLOURS)] for i, a in enumerate(plan.problem.apps)}


def build(plan: Plan) -> Picture:
    """The drawing data of ``plan``."""
    p = plan.problem
    pos = {"depot": (p.depot.x_m, p.depot.y_m)}
    pos.update({w.id: (w.x_m, w.y_m) for w in p.waypoints})
    d = p.drone
    charge = d.battery_wh * d.initial_charge
    mt: list[float] = []
    mk: list[float] = []
    et: list[float] = [0.0]
    rem: list[float] = [charge]
    used = 0.0
    service = {w.id: w.service_s for w in p.waypoints}
    for leg in plan.legs:
        mt += [leg.depart_s, leg.arrive_s]
        mk += [leg.mass_kg, leg.mass_kg]
        used += leg.energy_wh
        et.append(leg.arrive_s)
        rem.append(charge - used)
        hold = service.get(leg.to_id, 0.0)
        if leg.to_id != "depot" and hold > 0:
            mt += [leg.arrive_s, leg.arrive_s + hold]
            mk += [leg.mass_kg, leg.mass_kg]
            used += leg.hover_energy_wh
            et.append(leg.arrive_s + hold)
            rem.append(charge - used)
    status = "proven optimal" if plan.optimal else plan.method
    title = (
        f"{p.name}: met {plan.met}/{p.n}, {plan.energy_wh:.2f} of"
        f" {plan.energy_budget_wh:.2f} Wh ({status})"
    )
    return Picture(title, p.frame == "wgs84", pos, app_colours(plan), mt, mk, et, rem, d.reserve_wh)


def _tile_xy(lat: float, lon: float, z: int) -> tuple[float, float]:
    n = 2.0**z
    x = (lon + 180.0) / 360.0 * n
    r = math.radians(lat)
    y = (1.0 - math.asinh(math.tan(r)) / math.pi) / 2.0 * n
    return x, y


def _tile_lat(y: float, z: int) -> float:
    return math.degrees(math.atan(math.sinh(math.pi * (1 - 2 * y / 2.0**z))))


def tiles(plan: Plan, margin: float = 0.15) -> list[Tile]:
    """Web-Mercator tiles covering the route (WGS84 problems; empty for local ones), at the
    largest zoom that needs no more than :data:`MAX_TILES` tiles."""
    p = plan.problem
    if p.frame != "wgs84" or p.depot.lat is None or p.depot.lon is None:
        return []
    lat0, lon0 = p.depot.lat, p.depot.lon
    lats = [lat0] + [w.lat for w in p.waypoints if w.lat is not None]
    lons = [lon0] + [w.lon for w in p.waypoints if w.lon is not None]
    dlat = (max(lats) - min(lats)) * margin + 1e-3
    dlon = (max(lons) - min(lons)) * margin + 1e-3
    north, south = min(max(lats) + dlat, 85.0), max(min(lats) - dlat, -85.0)
    west, east = max(min(lons) - dlon, -180.0), min(max(lons) + dlon, 180.0)
    for z in range(17, 0, -1):
        x0, y0 = _tile_xy(north, west, z)
        x1, y1 = _tile_xy(south, east, z)
        xs = range(int(x0), int(x1) + 1)
        ys = range(int(y0), int(y1) + 1)
        if len(xs) * len(ys) <= MAX_TILES:
            break
    out: list[Tile] = []
    n = 2**z
    for tx in xs:
        for ty in ys:
            w_lon, e_lon = tx / n * 360.0 - 180.0, (tx + 1) / n * 360.0 - 180.0
            n_lat, s_lat = _tile_lat(ty, z), _tile_lat(ty + 1, z)
            wx, ny = geo.to_local(n_lat, w_lon, lat0, lon0)
            ex, sy = geo.to_local(s_lat, e_lon, lat0, lon0)
            out.append(Tile(TILE_URL.format(z=z, x=tx, y=ty), wx, ny, ex, sy))
    return out
