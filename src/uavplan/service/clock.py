"""The service's clock: UTC seconds since the Unix epoch, optionally running faster than
real time so that a simulated flight (``[autopilot] sim_speedup``) and its deadlines keep
the same proportions."""

from __future__ import annotations

import time
from datetime import datetime, timezone


class Clock:
    """``now()`` = start + (wall time since start) x ``speedup`` (UTC epoch seconds)."""

    def __init__(self, speedup: float = 1.0) -> None:
        if speedup <= 0:
            raise ValueError("speedup: must be > 0")
        self.speedup = speedup
        self._wall0 = time.time()
        self._mono0 = time.monotonic()

    def now(self) -> float:
        """Current service time, UTC epoch seconds."""
        return self._wall0 + (time.monotonic() - self._mono0) * self.speedup

    def wall_s(self, service_s: float) -> float:
        """Wall-clock seconds that a span of ``service_s`` service seconds takes."""
        return service_s / self.speedup


def iso(t: float | None) -> str | None:
    """UTC epoch seconds -> ISO 8601 with ``Z`` (millisecond precision); None stays None."""
    if t is None:
        return None
    return (
        datetime.fromtimestamp(t, tz=timezone.utc)
        .isoformat(timespec="milliseconds")
        .replace("+00:00", "Z")
    )
