"""``kill -9`` of the service in the middle of a burst: after a restart every request that
was acknowledged (201) is in the journal, with its status."""

from __future__ import annotations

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
    lock = threading.Lock()

    def client(i: int) -> None:
        name = f"app{i % 10:02d}"
        with httpx.Client(base_url=srv.url, timeout=5.0) as c:
            for k in range(60):
                try:
                    r = c.post(
                        "/v1/requests", json={**GOOD, "ref": f"{name}-{i}-{k}"}, headers=auth(name)
                    )
                except httpx.HTTPError:
                    return  # the server is gone
                if r.status_code == 201:
                    with lock:
                        acked.append((name, r.json()["id"]))
                        if len(acked) >= 150:
                            enough.set()

    threads = [threading.Thread(target=client, args=(i,)) for i in range(20)]
    for t in threads:
        t.start()
    assert enough.wait(30), "the burst did not get going"
    srv.kill9()
    for t in threads:
        t.join(30)
    assert not any(t.is_alive() for t in threads)
    assert 150 <= len(acked) < 1200, len(acked)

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
