"""``kill -9`` of the service in the middle of a burst: after a restart every request that
was acknowledged (201) is in the journal, with its status."""

from __future__ import annotations

import asyncio
import threading
from pathlib import Path

import httpx

from tests.service.conftest import TOKENS, auth, start_server, write_config

GOOD = {"lat": 52.2, "lon": 0.121, "payload_kg": 0.1, "deadline_in_s": 900}


def test_kill9_mid_burst_keeps_every_acknowledged_request(tmp_path: Path) -> None:
    cfg = write_config(tmp_path, TOKENS, extra_service="max_queued_per_app = 1000", quiet_s=60)
    srv = start_server(cfg)
    acked: list[tuple[str, str]] = []
    enough = threading.Event()

    async def burst() -> None:
        limits = httpx.Limits(max_connections=32)
        async with httpx.AsyncClient(base_url=srv.url, timeout=5.0, limits=limits) as c:

            async def one(name: str, k: int) -> None:
                try:
                    r = await c.post(
                        "/v1/requests", json={**GOOD, "ref": f"{name}-{k}"}, headers=auth(name)
                    )
                except httpx.HTTPError:
                    return
                if r.status_code == 201:
                    acked.append((name, r.json()["id"]))
                    if len(acked) >= 150:
                        enough.set()

            await asyncio.gather(*(one(f"app{i:02d}", k) for k in range(60) for i in range(10)))

    runner = threading.Thread(target=lambda: asyncio.run(burst()))
    runner.start()
    assert enough.wait(30), "the burst did not get going"
    srv.kill9()
    runner.join(30)
    assert not runner.is_alive()
    assert 150 <= len(acked) < 600, len(acked)

    again = start_server(cfg)
    try:
        with httpx.Client(base_url=again.url, timeout=10.0) as c:
            for name in {n for n, _ in acked}:
                got = c.get("/v1/requests", headers=auth(name)).json()["requests"]
                ids = {x["id"]: x for x in got}
                for n, rid in acked:
                    if n == name:
                        assert rid in ids, f"acknowledged request {rid} lost"
                        assert ids[rid]["status"] == "queued"
            total = len(c.get("/v1/requests", headers=auth("operator")).json()["requests"])
        assert total >= len(acked)
    finally:
        again.stop()
