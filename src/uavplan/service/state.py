"""What the planning service holds (the journal, intake, clock, tokens, vehicle, the planned
sortie and the one in the air) and how a failure inside its loop is answered
(:class:`DispatchError`, the ``planner_error`` event). The loop's steps build on
:class:`ServiceState`: :mod:`~uavplan.service.dispatch` (plan a batch, upload, take off),
:mod:`~uavplan.service.tracking` (follow the mission) and :mod:`~uavplan.service.replan`
(plan the remainder in flight); :mod:`~uavplan.service.planner` joins them."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Sequence
from typing import Any

from uavplan.service.clock import Clock
from uavplan.service.config import Config
from uavplan.service.in_flight import Flight
from uavplan.service.journal import Intake, Journal
from uavplan.service.sortie import SortiePlan
from uavplan.service.tokens import TokenBook
from uavplan.service.vehicle import Vehicle

log = logging.getLogger("uavplan.service.planner")


class DispatchError(Exception):
    """A dispatch that cannot happen; ``status`` is the HTTP status to answer with."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


class ServiceState:
    """The state the planner loop's steps share; :class:`~uavplan.service.planner.Service` is
    the whole service."""

    def __init__(
        self,
        config: Config,
        journal: Journal,
        clock: Clock,
        vehicle: Vehicle | None = None,
    ) -> None:
        self.config = config
        self.journal = journal
        self.intake = Intake(journal)
        self.clock = clock
        self.tokens = TokenBook(config.apps)
        self.vehicle = vehicle
        self.last_latency_ms: float | None = None
        self.last_upload_ms: float | None = None
        self.preview: SortiePlan | None = None
        self.preview_sortie: int | None = None
        self.flight: Flight | None = None
        self._changed_mono: float | None = time.monotonic()  # plan what the journal holds
        self._loop: asyncio.AbstractEventLoop | None = None
        self._wake: asyncio.Event | None = None
        self._waiters: list[asyncio.Future[dict[str, Any]]] = []
        self._stopping = False
        self._replan_why: str | None = None
        self.journal.recover(clock.now())

    def _poke(self) -> None:
        self._changed_mono = time.monotonic()
        if self._loop is not None and self._wake is not None:
            self._loop.call_soon_threadsafe(self._wake.set)

    def _planner_error(self, exc: Exception, waiters: Sequence[asyncio.Future[Any]] = ()) -> None:
        what = f"{type(exc).__name__}: {exc}"
        log.error("planner: %s", what, exc_info=exc)
        with contextlib.suppress(Exception):
            self.journal.event(
                self.clock.now(),
                "planner_error",
                error=what,
                sortie=self.flight.sortie if self.flight else self.preview_sortie,
            )
        for fut in [*waiters, *self._waiters]:
            if not fut.done():
                fut.set_exception(DispatchError(500, f"planner: {what}"))
        self._waiters = [f for f in self._waiters if not f.done()]
