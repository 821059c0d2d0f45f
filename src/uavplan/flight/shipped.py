"""The fitted flight quantities shipped with the package (``uavplan/flight/data/*.json``,
written by ``uavplan flight fit`` from the SITL traces in the repository's test data)."""

from __future__ import annotations

import json
from functools import cache
from importlib import resources


@cache
def shipped_fit(firmware: str) -> dict[str, float]:
    """The shipped fitted quantities of ``firmware``; empty if none is shipped."""
    f = resources.files("uavplan.flight") / "data" / f"{firmware}.json"
    if not f.is_file():
        return {}
    data = json.loads(f.read_text(encoding="utf-8"))
    return {str(k): float(v) for k, v in data.get("fitted", {}).items()}
