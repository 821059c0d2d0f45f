"""Starting the service: journal, clock, vehicle link, planner loop and HTTP server in one
process, and adding applications to a config file."""

from __future__ import annotations

import asyncio
import contextlib
import sys
from collections.abc import Callable
from pathlib import Path

from uavplan._files import write_text_atomic
from uavplan.service.clock import Clock
from uavplan.service.config import (
    APP_NAME,
    AppEntry,
    Config,
    ConfigError,
    app_block,
    config_from_dict,
    load_config,
    parse_toml,
)
from uavplan.service.planner import Service, Vehicle
from uavplan.service.sortie import warm_up
from uavplan.service.tokens import new_token, token_sha256

DEMO_APPS = ("parcels", "pharmacy", "lab-samples")


def add_app(path: Path, name: str, operator: bool) -> str:
    """Append ``[[apps]]`` for ``name`` to the config at ``path``; returns the new token.

    Only the token's SHA-256 is written. The file is validated before and after, and
    replaced whole (or left as it was).
    """
    if not APP_NAME.match(name):
        raise ConfigError(f"NAME: letters, digits, '_', '.', '-' only, got {name!r}")
    if not path.exists():
        raise ConfigError(f"--config: no such config file {path}")
    cfg = load_config(path)
    if any(a.name == name for a in cfg.apps):
        raise ConfigError(f"NAME: application {name!r} is already in {path}")
    token = new_token()
    text = path.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text += "\n"
    text += app_block(AppEntry(name, token_sha256(token), operator))
    config_from_dict(parse_toml(text), path)
    write_text_atomic(path, text)
    return token


def demo_apps() -> tuple[tuple[AppEntry, ...], dict[str, str]]:
    """Fresh tokens for the demo's three applications and its operator."""
    tokens = {n: new_token() for n in (*DEMO_APPS, "operator")}
    apps = tuple(AppEntry(n, token_sha256(t), n == "operator") for n, t in tokens.items())
    return apps, tokens


def make_vehicle(config: Config, clock: Clock) -> Vehicle:
    """The vehicle link of ``[autopilot] connection`` (with ``sim``: the simulated vehicle on
    a loopback port, behind the same MAVLink link a real autopilot gets)."""
    from uavplan.service.link import MavlinkLink

    ap = config.autopilot
    if ap.connection != "sim":
        return MavlinkLink(
            ap.connection,
            firmware=ap.firmware,
            timeout_s=ap.upload_timeout_s,
            retries=ap.upload_retries,
        )
    from uavplan.service.sim import SimVehicle

    link = MavlinkLink(
        "udpin://127.0.0.1:0",
        firmware=ap.firmware,
        timeout_s=ap.upload_timeout_s,
        retries=ap.upload_retries,
    )
    sim = SimVehicle(config, clock)
    try:
        sim.start(link.local_port())
    except BaseException:
        link.close()
        raise
    link.attach(sim)
    return link


def demo_requests(service: Service) -> int:
    """Queue the shipped campus example's requests as the demo's applications (deadlines
    from now). Returns how many were queued."""
    import json
    from importlib import resources

    from uavplan.service.journal import NewItem

    text = (resources.files("uavplan") / "examples" / "campus_deliveries.json").read_text()
    now = service.clock.now()
    n = 0
    for w in json.loads(text)["waypoints"]:
        fields = {
            "lat": w["lat"],
            "lon": w["lon"],
            "payload_kg": w["payload_kg"],
            "deadline": now + float(w["deadline_s"]) + 60.0,
            "service_s": float(w.get("service_s", 0.0)),
            "ref": w["id"],
        }
        item = NewItem(w["app"], fields, now, f"demo-{w['id']}", 1000)
        row, _ = service.intake.submit(item).result(10)
        service.submitted(row)
        n += 1
    return n


async def serve_async(
    config: Config,
    announce: Callable[[str], None],
    with_vehicle: bool = True,
    demo_token: str | None = None,
) -> None:
    """Run until SIGINT/SIGTERM: planner loop, vehicle link and HTTP server. With
    ``demo_token`` (the operator's), queue the demo's requests and print the page's address."""
    import uvicorn

    from uavplan.service.api import create_app
    from uavplan.service.journal import Journal

    sim = config.autopilot.connection == "sim"
    clock = Clock(config.autopilot.sim_speedup if sim else 1.0)
    journal = Journal(config.service.journal)
    vehicle: Vehicle | None = None
    if with_vehicle:
        vehicle = make_vehicle(config, clock)
    service = Service(config, journal, clock, vehicle)
    ready_s = await asyncio.to_thread(warm_up, config)
    announce(f"planner: solver kernels ready in {ready_s:.1f} s")
    app = create_app(service)
    server = uvicorn.Server(
        uvicorn.Config(
            app,
            host=config.service.host,
            port=config.service.port,
            log_level="warning",
            lifespan="off",
            timeout_graceful_shutdown=2,
        )
    )
    planner = asyncio.create_task(service.run())
    serving = asyncio.create_task(server.serve())
    while not server.started and not serving.done():
        await asyncio.sleep(0.01)
    if server.started:
        host, port = server.servers[0].sockets[0].getsockname()[:2]
        announce(f"listening on http://{host}:{port}")
        if demo_token is not None:
            n = await asyncio.to_thread(demo_requests, service)
            announce(f"demo: {n} requests queued; open http://{host}:{port}/#token={demo_token}")
            announce("demo: press Dispatch on the page (or POST /v1/dispatch) to fly the sortie")
    try:
        await serving
    finally:
        service.stop()
        with contextlib.suppress(Exception):
            await asyncio.wait_for(planner, 5)
        if vehicle is not None:
            vehicle.close()
        service.intake.close()
        journal.close()


def serve(config: Config, with_vehicle: bool = True, demo_token: str | None = None) -> None:
    """Blocking :func:`serve_async`; prints the address on standard output."""

    def announce(line: str) -> None:
        print(line, flush=True)

    asyncio.run(serve_async(config, announce, with_vehicle, demo_token))
    sys.stdout.flush()
