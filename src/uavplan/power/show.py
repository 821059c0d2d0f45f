"""What ``uavplan power show`` prints and plots: a profile's curves at several masses."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uavplan._files import write_atomic
from uavplan.errors import require
from uavplan.power.models import GRID_TOP_MS
from uavplan.power.profiles import DroneProfile


@dataclass(frozen=True)
class MassSummary:
    """A profile's figures at one total mass (SI units; endurance in minutes)."""

    mass_kg: float
    hover_power_w: float
    hover_endurance_min: float
    max_speed_ms: float
    best_range_speed_ms: float
    min_energy_per_m_j: float
    best_endurance_speed_ms: float
    min_power_w: float
    power_at_v_min_w: float
    power_at_v_max_w: float


def default_masses(profile: DroneProfile, n: int = 5) -> list[float]:
    """``n`` total masses (kg) evenly from empty to maximum take-off mass."""
    return [float(m) for m in np.linspace(profile.empty_mass_kg, profile.max_takeoff_mass_kg, n)]


def summarize(profile: DroneProfile, masses_kg: Sequence[float]) -> list[MassSummary]:
    """Per mass: hover power and endurance on the energy budget (battery less reserve), the
    thrust-limited maximum speed, the energy-optimal (maximum-range) and endurance-optimal
    speeds on a 0.01 m/s grid up to the maximum speed, and power at the profile's v_min, v_max.
    """
    model = profile.power
    budget_wh = profile.battery_wh * (1.0 - profile.reserve_fraction)
    out = []
    for m in masses_kg:
        vmax = float(model.max_speed_ms(m))
        hover = float(model.hover_power_w(m))
        if vmax > 0.5:
            v_best = model.best_range_speed_ms(m, v_lo=0.5)
            epm = float(model.energy_per_m_j(m, v_best))
            v_end = model.best_endurance_speed_ms(m)
            p_end = float(model.power_w(m, v_end))
        else:
            v_best = v_end = 0.0
            epm = float("nan")
            p_end = hover
        out.append(
            MassSummary(
                mass_kg=float(m),
                hover_power_w=hover,
                hover_endurance_min=budget_wh / hover * 60.0 if hover > 0 else float("inf"),
                max_speed_ms=vmax,
                best_range_speed_ms=v_best,
                min_energy_per_m_j=epm,
                best_endurance_speed_ms=v_end,
                min_power_w=p_end,
                power_at_v_min_w=float(model.power_w(m, profile.v_min_ms)),
                power_at_v_max_w=float(model.power_w(m, profile.v_max_ms)),
            )
        )
    return out


def plot_profile(
    profile: DroneProfile, masses_kg: Sequence[float], path: str | Path, *, v_top_ms: float = 0.0
) -> None:
    """Write a PNG of power and energy per metre vs speed (minimum marked, maximum speed
    dashed), and of maximum speed and hover endurance vs mass. Written atomically.

    ``v_top_ms``: right end of the speed axis (m/s); default the largest maximum speed.
    Needs matplotlib (``pip install 'uavplan[plot]'``).
    """
    require("matplotlib", "plot").use("Agg")
    plt = require("matplotlib.pyplot", "plot")
    model = profile.power
    rows = summarize(profile, masses_kg)
    top = min(v_top_ms if v_top_ms > 0 else max(r.max_speed_ms for r in rows), GRID_TOP_MS)
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(15, 4.3))
    for r in rows:
        vm = min(top, r.max_speed_ms)
        v = np.arange(0.0, vm + 1e-9, 0.05)
        if v.size < 2:
            continue
        pw = np.asarray(model.power_w(np.full_like(v, r.mass_kg), v))
        (line,) = ax1.plot(v, pw, label=f"{r.mass_kg:.3g} kg")
        c = line.get_color()
        ax1.axvline(r.max_speed_ms, color=c, ls="--", lw=0.8) if r.max_speed_ms <= top else None
        vv = v[v >= 0.5]
        ax2.plot(vv, pw[v >= 0.5] / vv, color=c)
        ax2.plot(r.best_range_speed_ms, r.min_energy_per_m_j, "o", color=c)
    band = (profile.v_min_ms, profile.v_max_ms)
    for ax in (ax1, ax2):
        ax.axvspan(band[0], band[1], color="0.92", zorder=0)
        ax.set_xlabel("speed (m/s)")
        ax.grid(alpha=0.3)
    ax1.set_ylabel("electrical power (W)")
    ax1.set_title("power vs speed (dashed: thrust-limited max speed)")
    ax1.legend(title="total mass", fontsize=8)
    ax2.set_ylabel("energy per metre (J/m)")
    ax2.set_title("energy per metre (dot: energy-optimal speed)")
    finite = [r.min_energy_per_m_j for r in rows if np.isfinite(r.min_energy_per_m_j)]
    if finite:
        ax2.set_ylim(0, 4.0 * max(finite))
    mg = np.linspace(profile.empty_mass_kg, profile.max_takeoff_mass_kg, 41)
    ax3.plot(mg, np.asarray(model.max_speed_ms(mg)), color="C0")
    ax3.set_xlabel("total mass (kg)")
    ax3.set_ylabel("max level speed (m/s)", color="C0")
    ax3.set_ylim(bottom=0)
    ax3.grid(alpha=0.3)
    budget = profile.battery_wh * (1.0 - profile.reserve_fraction)
    ax4 = ax3.twinx()
    ax4.plot(mg, budget / np.asarray(model.hover_power_w(mg)) * 60.0, color="C3")
    ax4.set_ylabel("hover endurance on the budget (min)", color="C3")
    ax4.set_ylim(bottom=0)
    ax3.set_title("limits vs mass")
    kind = profile.raw.get("power_model", {}).get("type", "")
    fig.suptitle(f"{profile.name} ({kind} power model)")
    fig.tight_layout()
    try:
        write_atomic(Path(path), lambda tmp: fig.savefig(tmp, dpi=100))
    finally:
        plt.close(fig)
