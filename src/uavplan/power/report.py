"""Pictures and tables of a power model: what a user looks at before trusting a profile."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uavplan.errors import require
from uavplan.power.models import KernelPowerModel


def curves(
    model: KernelPowerModel, masses_kg: Sequence[float], v_max_ms: float, step_ms: float = 0.05
) -> list[dict[str, Any]]:
    """Per mass (kg): speeds (m/s), power (W), energy per metre (J/m), the maximum-range and
    endurance speeds (m/s), the thrust-limited maximum speed (m/s) and hover power (W)."""
    out = []
    for m in masses_kg:
        top = min(v_max_ms, float(model.max_speed_ms(m)))
        v = np.arange(step_ms, top + 1e-9, step_ms)
        pw = np.asarray(model.power_w(np.full_like(v, m), v))
        epm = pw / v
        out.append(
            {
                "mass_kg": float(m),
                "speed_ms": v,
                "power_w": pw,
                "energy_per_m_j": epm,
                "best_range_speed_ms": float(v[int(np.argmin(epm))]) if v.size else 0.0,
                "best_endurance_speed_ms": float(v[int(np.argmin(pw))]) if v.size else 0.0,
                "max_speed_ms": float(model.max_speed_ms(m)),
                "hover_power_w": float(model.hover_power_w(m)),
            }
        )
    return out


def plot(
    model: KernelPowerModel,
    masses_kg: Sequence[float],
    path: str | Path,
    *,
    v_max_ms: float = 16.0,
    band_ms: tuple[float, float] | None = None,
    title: str | None = None,
) -> None:
    """Write a PNG: power vs speed and energy per metre vs speed (minimum marked) per mass.

    ``band_ms`` shades a speed range (e.g. the profile's v_min..v_max). Needs matplotlib
    (``pip install uavplan[plot]``).
    """
    require("matplotlib", "plot").use("Agg")
    plt = require("matplotlib.pyplot", "plot")
    data = curves(model, masses_kg, v_max_ms)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for c in data:
        label = f"{c['mass_kg']:.2f} kg"
        (line,) = ax1.plot(c["speed_ms"], c["power_w"], label=label)
        ax2.plot(c["speed_ms"], c["energy_per_m_j"], color=line.get_color(), label=label)
        k = int(np.argmin(c["energy_per_m_j"]))
        ax2.plot(c["speed_ms"][k], c["energy_per_m_j"][k], "o", color=line.get_color())
    for ax in (ax1, ax2):
        if band_ms is not None:
            ax.axvspan(band_ms[0], band_ms[1], color="0.9", zorder=0)
        ax.set_xlabel("speed (m/s)")
        ax.grid(alpha=0.3)
    ax1.set_ylabel("electrical power (W)")
    ax2.set_ylabel("energy per metre (J/m)")
    ax2.set_ylim(0, min(60.0, float(max(np.max(c["energy_per_m_j"]) for c in data))))
    ax2.legend(title="total mass", fontsize=8)
    ax1.set_title("power vs speed")
    ax2.set_title("energy per metre (dot: maximum-range speed)")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
