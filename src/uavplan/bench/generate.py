"""Seeded benchmark generator: the paper's suite and a scaling suite, as problem JSON.

The paper (Tsoutsouras et al., section "Experimental Setup and Evaluation") samples 5 to 10
waypoints uniformly around two real institutions, draws payloads from three uniform mass
classes (light, medium, heavy) and deadlines from a uniform distribution that accounts for
the 3-8 m/s speed range, three instances per combination, and names them like ``M_C3``
(medium payloads, depot C, third instance). This module regenerates such a suite
byte-identically from a seed: every random draw comes from a NumPy PCG64 stream seeded with
``(seed, n, class, depot, instance)``, and every number is rounded before it is written.

The chosen numbers and why are in ``benchmarks/README.md``; the constants below are the
single source of them.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uavplan.errors import OptionError
from uavplan.geo import to_wgs84

DEPOTS: dict[str, tuple[str, float, float]] = {
    "A": ("Addenbrooke's Hospital, Cambridge", 52.1760, 0.1400),
    "C": (
        "University of Cambridge Department of Engineering, Trumpington Street",
        52.19827,
        0.121579,
    ),
}
"""Depot letter -> (place, latitude deg, longitude deg), WGS84, from the places'
published coordinates (A: 52°10'34"N 0°08'24"E; C: 52°11'54"N 0°07'18"E)."""

PAYLOAD_CLASSES: dict[str, tuple[float, float]] = {
    "L": (0.010, 0.030),
    "M": (0.030, 0.060),
    "H": (0.060, 0.095),
}
"""Payload class -> uniform range (kg) per waypoint. Heavy at n = 10 carries at most
0.95 kg, so the take-off mass stays under quad-1kg's 2.0 kg maximum take-off mass."""

CLASS_NAMES = {"L": "light", "M": "medium", "H": "heavy"}

RADIUS_M = 2000.0
"""Radius (m) of the disc around the depot that waypoints are sampled from, uniformly by
area, for n <= 10 (see benchmarks/README.md for the reasoning)."""

V_MIN_MS = 3.0
V_MAX_MS = 8.0
"""The paper's speed range (m/s), which the deadline distribution accounts for."""

DEADLINE_WINDOW_M = 5.0 * RADIUS_M
"""Deadline slack distance (m): a deadline is the direct flight time at v_max plus a slack
drawn uniformly from [SLACK_MIN_FRACTION, 1] x DEADLINE_WINDOW_M / v_mid, v_mid the middle
of the speed range."""

SLACK_MIN_FRACTION = 0.2
"""Lower end of the slack draw, as a fraction of the window."""

PAPER_SIZES = (5, 6, 7, 8, 9, 10)
SCALING_SIZES = (12, 15, 20, 25, 30, 35, 40, 50, 100)
PAPER_INSTANCES = 3
SCALING_INSTANCES = 2
SCALING_VARIANTS = ("base", "pickup", "service")
"""Scaling-suite variants: deliveries only; about a quarter of the waypoints are pickups
(negative payload); every waypoint has a service (hover) time of 5-30 s."""

PICKUP_SHARE = 0.25
SERVICE_RANGE_S = (5.0, 30.0)
"""Service (hover) time range (s) per waypoint of the ``service`` variant, for n <= 10."""
RANDOM_RADIUS_M = 1500.0
"""Radius (m) of the disc of the ``random`` latency instances (:func:`random_instance`)."""
RANDOM_PAYLOAD_KG = (0.02, 0.08)
"""Uniform range (kg) of a ``random`` instance's parcels (medium)."""
RANDOM_APPS = 3
"""Applications of a ``random`` instance, asking in turn."""
APPS = ("medical", "parcels", "food", "lab-samples")
DEFAULT_SEED = 2019
DRONE = "quad-1kg"


@dataclass(frozen=True)
class Spec:
    """One instance to generate: suite, size, payload class, depot, instance index (1-based)
    and variant."""

    suite: str
    n: int
    cls: str
    depot: str
    k: int
    variant: str = "base"

    @property
    def name(self) -> str:
        """The instance's name, e.g. ``n07/M_C3`` or ``n050/pickup_M_A2``."""
        if self.suite == "paper":
            return f"n{self.n:02d}/{self.cls}_{self.depot}{self.k}"
        return f"n{self.n:03d}/{self.variant}_{self.cls}_{self.depot}{self.k}"

    def seed_words(self, seed: int) -> list[int]:
        """The integers the instance's random stream is seeded with."""
        return [
            seed,
            0 if self.suite == "paper" else 1,
            self.n,
            "LMH".index(self.cls),
            "AC".index(self.depot),
            self.k,
            SCALING_VARIANTS.index(self.variant),
        ]


def specs(suite: str) -> Iterator[Spec]:
    """Every instance of ``suite`` (``paper`` or ``scaling``), in a fixed order."""
    if suite == "paper":
        for n in PAPER_SIZES:
            for cls in PAYLOAD_CLASSES:
                for depot in DEPOTS:
                    for k in range(1, PAPER_INSTANCES + 1):
                        yield Spec("paper", n, cls, depot, k)
    elif suite == "scaling":
        for n in SCALING_SIZES:
            for variant in SCALING_VARIANTS:
                for k in range(1, SCALING_INSTANCES + 1):
                    depot = "AC"[(k - 1) % 2]
                    yield Spec("scaling", n, "M", depot, k, variant)
    else:
        raise OptionError(f"suite: unknown {suite!r} (known: paper, scaling)")


def instance(spec: Spec, seed: int = DEFAULT_SEED) -> dict[str, Any]:
    """The problem JSON document of one instance.

    Waypoints are uniform by area on a disc around the depot (radius :data:`RADIUS_M`,
    shrunk by sqrt(10 / n) above n = 10 so that a tour keeps about the length of a 10-stop
    tour); payloads and service times are uniform over their ranges, scaled by 10 / n above
    n = 10 (so the total payload stays under 1 kg and the total hover time that of 10
    stops); deadline = direct distance / v_max + a uniform slack (see
    :data:`DEADLINE_WINDOW_M`, the same for every n, as the tour's duration is);
    2-4 applications, each asking at least once.
    """
    rng = np.random.default_rng(np.random.SeedSequence(spec.seed_words(seed)))
    place, lat0, lon0 = DEPOTS[spec.depot]
    n = spec.n
    shrink = 1.0 if n <= 10 else 10.0 / n
    radius = RADIUS_M * math.sqrt(shrink)
    lo, hi = PAYLOAD_CLASSES[spec.cls]
    n_apps = int(rng.integers(2, 5))
    apps = [APPS[i % n_apps] for i in range(n)]
    perm = rng.permutation(n)
    apps = [apps[int(i)] for i in perm]
    v_mid = 0.5 * (V_MIN_MS + V_MAX_MS)
    n_pick = round(PICKUP_SHARE * n) if spec.variant == "pickup" else 0
    pickups = set(int(i) for i in rng.choice(n, size=n_pick, replace=False)) if n_pick else set()
    wps: list[dict[str, Any]] = []
    for i in range(n):
        r = radius * math.sqrt(float(rng.random()))
        th = 2.0 * math.pi * float(rng.random())
        x, y = r * math.cos(th), r * math.sin(th)
        lat, lon = to_wgs84(x, y, lat0, lon0)
        payload = float(rng.uniform(lo, hi)) * shrink
        slack = float(rng.uniform(SLACK_MIN_FRACTION, 1.0)) * DEADLINE_WINDOW_M / v_mid
        deadline = r / V_MAX_MS + slack
        item: dict[str, Any] = {
            "id": f"wp{i + 1:02d}" if n < 100 else f"wp{i + 1:03d}",
            "lat": round(lat, 6),
            "lon": round(lon, 6),
            "payload_kg": round(-payload if i in pickups else payload, 4),
            "deadline_s": round(deadline, 1),
            "app": apps[i],
        }
        if spec.variant == "service":
            item["service_s"] = round(float(rng.uniform(*SERVICE_RANGE_S)) * shrink, 1)
        wps.append(item)
    return {
        "name": spec.name,
        "description": (
            f"{spec.suite} suite: {n} waypoints, {CLASS_NAMES[spec.cls]} payloads"
            f" ({lo * shrink:g}-{hi * shrink:g} kg), depot {spec.depot} ({place}),"
            f" instance {spec.k}, variant {spec.variant}, seed {seed}"
        ),
        "depot": {"lat": lat0, "lon": lon0},
        "waypoints": wps,
        "drone": DRONE,
    }


def dumps(doc: dict[str, Any]) -> str:
    """The canonical text of a problem document (what is written to disk)."""
    return json.dumps(doc, indent=2, ensure_ascii=False) + "\n"


def write_suite(suite: str, out: Path, seed: int = DEFAULT_SEED) -> list[Path]:
    """Write every instance of ``suite`` under ``out`` (``out/n07/M_C3.json``, ...) and a
    ``suite.json`` manifest; returns the instance paths written."""
    paths = []
    names = []
    for spec in specs(suite):
        path = out / f"{spec.name}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(dumps(instance(spec, seed)), encoding="utf-8")
        paths.append(path)
        names.append(spec.name)
    manifest = {
        "suite": suite,
        "seed": seed,
        "generator": "uavplan.bench.generate",
        "depots": {k: {"place": v[0], "lat": v[1], "lon": v[2]} for k, v in DEPOTS.items()},
        "radius_m": RADIUS_M,
        "payload_classes_kg": {k: list(v) for k, v in PAYLOAD_CLASSES.items()},
        "deadline_window_m": DEADLINE_WINDOW_M,
        "speed_range_ms": [V_MIN_MS, V_MAX_MS],
        "drone": DRONE,
        "instances": names,
    }
    (out / "suite.json").write_text(dumps(manifest), encoding="utf-8")
    return paths


def random_instance(n: int, seed: int, radius_m: float = RANDOM_RADIUS_M) -> dict[str, Any]:
    """The problem JSON document of a ``random`` latency instance (what
    ``benchmarks/solver_speed.py`` times): ``n`` waypoints uniform by area on a disc of
    ``radius_m`` metres around the depot, in a local frame (``x_m``, ``y_m``); parcels
    uniform over :data:`RANDOM_PAYLOAD_KG`; deadlines uniform on [0.2, 1] x ``n`` x
    ``radius_m`` / 5 m/s seconds (spread over what 3-8 m/s allows); :data:`RANDOM_APPS`
    applications; the :data:`DRONE` profile. Drawn from ``numpy.random.default_rng(seed)``.
    """
    rng = np.random.default_rng(seed)
    wps = []
    for i in range(n):
        r = radius_m * np.sqrt(rng.random())
        th = rng.random() * 2 * np.pi
        wps.append(
            {
                "id": f"w{i}",
                "x_m": float(r * np.cos(th)),
                "y_m": float(r * np.sin(th)),
                "payload_kg": float(rng.uniform(*RANDOM_PAYLOAD_KG)),
                "deadline_s": float(rng.uniform(0.2, 1.0) * n * radius_m / 5.0),
                "app": f"app{i % RANDOM_APPS}",
            }
        )
    return {
        "name": f"n{n}-s{seed}",
        "depot": {"x_m": 0, "y_m": 0},
        "waypoints": wps,
        "drone": DRONE,
    }
