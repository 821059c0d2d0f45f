"""The HTTP API (FastAPI), versioned under ``/v1``; the schema is served at
``/v1/openapi.json``.

Applications authenticate with ``Authorization: Bearer TOKEN``; the application is taken from
the token, never from the body. An application sees, changes and cancels only its own
requests (another's are 404). Operators may dispatch and see every request and stop.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Awaitable, Callable, MutableMapping
from datetime import datetime, timezone
from typing import Annotated, Any

from fastapi import Depends, FastAPI, Header, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse
from pydantic import BaseModel, ConfigDict, Field, model_validator

from uavplan.service.clock import iso
from uavplan.service.config import AppEntry
from uavplan.service.journal import IdempotencyConflict, JournalError, NewItem, QueueFull
from uavplan.service.page import PAGE_HTML
from uavplan.service.planner import DispatchError, Service

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]


class NewRequest(BaseModel):
    """A delivery (``payload_kg`` > 0), a pickup (< 0) or a visit (0)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    lat: float = Field(ge=-90, le=90, description="latitude, degrees (WGS84)")
    lon: float = Field(ge=-180, le=180, description="longitude, degrees (WGS84)")
    payload_kg: float = Field(description="parcel mass dropped (kg); negative: picked up")
    deadline: datetime | None = Field(None, description="latest arrival, ISO 8601 with zone")
    deadline_in_s: float | None = Field(None, gt=0, description="latest arrival, s from now")
    service_s: float = Field(0.0, ge=0, le=3600, description="hover time at the stop, s")
    ref: str | None = Field(None, max_length=200, description="the client's own reference")

    @model_validator(mode="after")
    def _one_deadline(self) -> NewRequest:
        if (self.deadline is None) == (self.deadline_in_s is None):
            raise ValueError("give exactly one of deadline and deadline_in_s")
        if self.deadline is not None and self.deadline.tzinfo is None:
            raise ValueError("deadline: needs a time zone (e.g. 2026-01-01T12:00:00Z)")
        return self


class BodyLimit:
    """ASGI middleware: a request body over ``max_bytes`` gets 413 before the app reads it."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers") or [])
        declared = headers.get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.max_bytes:
            await self._too_large(send)
            return
        chunks: list[bytes] = []
        size = 0
        more = True
        while more:
            message = await receive()
            if message["type"] != "http.request":
                break
            body = message.get("body", b"")
            size += len(body)
            if size > self.max_bytes:
                await self._too_large(send)
                return
            chunks.append(body)
            more = bool(message.get("more_body", False))
        whole = b"".join(chunks)
        sent = False

        async def replay() -> Message:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": whole, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _too_large(self, send: Send) -> None:
        body = f'{{"error":"body: larger than the limit of {self.max_bytes} bytes"}}'.encode()
        await send(
            {
                "type": "http.response.start",
                "status": 413,
                "headers": [
                    (b"content-type", b"application/json"),
                    (b"content-length", str(len(body)).encode()),
                    (b"connection", b"close"),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})


def request_view(row: dict[str, Any]) -> dict[str, Any]:
    """A journal row as the API shows it (times ISO 8601 UTC)."""
    out: dict[str, Any] = {
        "id": row["id"],
        "app": row["app"],
        "status": row["status"],
        "lat": row["lat"],
        "lon": row["lon"],
        "payload_kg": row["payload_kg"],
        "deadline": iso(row["deadline"]),
        "service_s": row["service_s"],
        "ref": row["ref"],
        "created": iso(row["created"]),
        "updated": iso(row["updated"]),
    }
    if row["sortie"] is not None:
        out["sortie"] = row["sortie"]
    if row["predicted_arrival"] is not None:
        out["predicted_arrival"] = iso(row["predicted_arrival"])
    if row["arrived_at"] is not None:
        out["delivered_at"] = iso(row["arrived_at"])
        out["met"] = bool(row["met"])
    if row["reason"]:
        out["reason"] = row["reason"]
    return out


def _field(loc: tuple[Any, ...]) -> str:
    parts = [str(p) for p in loc if p != "body"] or ["body"]
    return ".".join(parts)


def _service(request: Request) -> Service:
    svc: Service = request.app.state.service
    return svc


def caller(request: Request, authorization: Annotated[str | None, Header()] = None) -> AppEntry:
    """The application (or operator) whose bearer token this is; 401 otherwise."""
    scheme, _, token = (authorization or "").partition(" ")
    svc = _service(request)
    entry = svc.tokens.lookup(token.strip()) if scheme.lower() == "bearer" else None
    if entry is None:
        raise HTTPException(
            401,
            "Authorization: missing or unknown bearer token",
            headers={"WWW-Authenticate": "Bearer"},
        )
    return entry


def operator(who: Annotated[AppEntry, Depends(caller)]) -> AppEntry:
    """The caller, who must be the operator; 403 otherwise."""
    if not who.operator:
        raise HTTPException(403, "operator: this endpoint is for the operator only")
    return who


Caller = Annotated[AppEntry, Depends(caller)]
Operator = Annotated[AppEntry, Depends(operator)]


def create_app(service: Service) -> FastAPI:
    """The FastAPI application serving ``service``."""
    cfg = service.config
    api = FastAPI(
        title="uavplan service",
        version="1",
        description="Submit deliveries to an on-drone planner; follow them to the door.",
        openapi_url="/v1/openapi.json",
        docs_url=None,
        redoc_url=None,
    )
    api.state.service = service

    @api.exception_handler(RequestValidationError)
    async def _invalid(_: Request, exc: RequestValidationError) -> JSONResponse:
        errors = exc.errors()
        first = errors[0] if errors else {"loc": ("body",), "msg": "invalid"}
        msg = str(first.get("msg", "invalid")).removeprefix("Value error, ")
        return JSONResponse(
            status_code=422,
            content={
                "error": f"{_field(tuple(first.get('loc', ())))}: {msg}",
                "detail": [
                    {"field": _field(tuple(e.get("loc", ()))), "msg": e.get("msg")} for e in errors
                ],
            },
        )

    @api.exception_handler(HTTPException)
    async def _http(_: Request, exc: HTTPException) -> JSONResponse:
        return JSONResponse(
            status_code=exc.status_code,
            content={"error": exc.detail},
            headers=exc.headers,
        )

    @api.get("/healthz", tags=["service"])
    def healthz() -> dict[str, Any]:
        """Liveness: the process answers and the journal is readable."""
        service.journal.events(limit=1)
        return {"ok": True}

    @api.get("/", response_class=HTMLResponse, include_in_schema=False)
    def page() -> HTMLResponse:
        return HTMLResponse(PAGE_HTML)

    @api.post("/v1/requests", status_code=201, tags=["requests"])
    async def submit(
        body: NewRequest,
        who: Caller,
        idempotency_key: Annotated[str | None, Header(max_length=200)] = None,
    ) -> JSONResponse:
        """Queue a delivery or pickup. 201 once it is durably in the journal."""
        drone = cfg.drone
        capacity = drone.max_takeoff_mass_kg - drone.empty_mass_kg
        if abs(body.payload_kg) > capacity + 1e-12:
            raise HTTPException(
                422,
                f"payload_kg: {abs(body.payload_kg):g} kg exceeds what the drone can carry"
                f" ({capacity:g} kg)",
            )
        now = service.clock.now()
        if body.deadline is not None:
            deadline = body.deadline.astimezone(timezone.utc).timestamp()
        else:
            assert body.deadline_in_s is not None
            deadline = now + body.deadline_in_s
        if not math.isfinite(deadline):
            raise HTTPException(422, "deadline: not a finite time")
        fields = {
            "lat": body.lat,
            "lon": body.lon,
            "payload_kg": body.payload_kg,
            "deadline": deadline if body.deadline is not None else None,
            "deadline_in_s": body.deadline_in_s,
            "service_s": body.service_s,
            "ref": body.ref,
        }
        item = NewItem(
            who.name,
            {**fields, "deadline": deadline},
            now,
            idempotency_key,
            cfg.service.max_queued_per_app,
            fields,
        )
        try:
            row, created = await asyncio.wrap_future(service.intake.submit(item))
        except IdempotencyConflict as exc:
            raise HTTPException(409, str(exc)) from None
        except QueueFull as exc:
            raise HTTPException(429, str(exc)) from None
        if created:
            service.submitted(row)
        headers = {} if created else {"Idempotent-Replayed": "true"}
        return JSONResponse(
            status_code=201,
            content={"id": row["id"], "status": row["status"]},
            headers=headers,
        )

    @api.get("/v1/requests", tags=["requests"])
    def list_requests(who: Caller) -> dict[str, Any]:
        """The caller's own requests (the operator: every request), oldest first."""
        rows = service.journal.requests(None if who.operator else who.name)
        return {"requests": [request_view(r) for r in rows]}

    def _own(who: AppEntry, rid: str) -> dict[str, Any]:
        row = service.journal.request(rid)
        if row is None or (row["app"] != who.name and not who.operator):
            raise HTTPException(404, f"id: no request {rid}")
        return row

    @api.get("/v1/requests/{rid}", tags=["requests"])
    def get_request(rid: str, who: Caller) -> dict[str, Any]:
        """One of the caller's requests."""
        return request_view(_own(who, rid))

    @api.delete("/v1/requests/{rid}", tags=["requests"])
    def cancel_request(rid: str, who: Caller) -> dict[str, Any]:
        """Cancel one of the caller's requests not yet flown."""
        row = _own(who, rid)
        try:
            out = service.journal.cancel(row["app"], rid, service.clock.now())
        except JournalError as exc:
            raise HTTPException(409, str(exc)) from None
        if out is None:  # pragma: no cover - _own checked it
            raise HTTPException(404, f"id: no request {rid}")
        service.cancelled(out)
        return request_view(out)

    @api.post("/v1/dispatch", tags=["operator"])
    async def dispatch(_: Operator) -> dict[str, Any]:
        """Load the planned sortie's parcels and take off (plans first if a batch is open)."""
        try:
            return await service.dispatch()
        except DispatchError as exc:
            raise HTTPException(exc.status, str(exc)) from None

    @api.get("/v1/plan", tags=["requests"])
    def plan(who: Caller) -> dict[str, Any]:
        """The current sortie: an application sees its own stops, the operator all."""
        return service.plan_view(None if who.operator else who.name)

    @api.get("/v1/status", tags=["service"])
    def status(who: Caller) -> dict[str, Any]:
        """Mission state, position, battery, last planning latency, queue length."""
        return {**service.status(), "you": {"app": who.name, "operator": who.operator}}

    @api.get("/v1/events", tags=["operator"])
    def events(_: Operator, since: int = 0) -> dict[str, Any]:
        """The timeline: requests, plans, uploads, take-off, deliveries (service time)."""
        evs = service.journal.events(since_id=since)
        return {
            "events": [
                {**e["detail"], "id": e["id"], "t": iso(e["t"]), "kind": e["kind"]} for e in evs
            ]
        }

    api.add_middleware(BodyLimit, max_bytes=cfg.service.max_body_bytes)
    return api
