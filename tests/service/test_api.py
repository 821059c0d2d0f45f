"""The HTTP API against a real service process: authentication, isolation between
applications, bad and oversized bodies, idempotency, queue limits, concurrency."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import httpx
import pytest

from tests.service.conftest import TOKENS, Server, auth

GOOD: dict[str, Any] = {"lat": 52.2, "lon": 0.121, "payload_kg": 0.1, "deadline_in_s": 900}


def _client(server: Server) -> httpx.Client:
    return httpx.Client(base_url=server.url, timeout=10.0)


def test_health_and_schema(server: Server) -> None:
    with _client(server) as c:
        assert c.get("/healthz").json() == {"ok": True}
        schema = c.get("/v1/openapi.json").json()
    for path in ("/v1/requests", "/v1/requests/{rid}", "/v1/dispatch", "/v1/plan", "/v1/status"):
        assert path in schema["paths"], path
    assert set(schema["paths"]["/v1/requests/{rid}"]) == {"get", "delete"}


@pytest.mark.parametrize(
    "headers",
    [
        {},
        {"Authorization": "Bearer not-a-token"},
        {"Authorization": f"Basic {TOKENS['app01']}"},
        {"Authorization": f"Bearer {TOKENS['app01']}x"},
        {"Authorization": "Bearer"},
    ],
)
def test_bad_tokens_get_401(server: Server, headers: dict[str, str]) -> None:
    with _client(server) as c:
        for method, path in (
            ("POST", "/v1/requests"),
            ("GET", "/v1/requests"),
            ("GET", "/v1/plan"),
            ("GET", "/v1/status"),
            ("POST", "/v1/dispatch"),
        ):
            r = c.request(method, path, headers=headers, json=GOOD if method == "POST" else None)
            assert r.status_code == 401, (method, path, r.text)
            assert r.headers["www-authenticate"] == "Bearer"
        listed = c.get("/v1/requests", headers=auth("operator")).json()["requests"]
    assert not [x for x in listed if x["app"] == "app01"], "a refused POST stored something"


def test_application_cannot_dispatch(server: Server) -> None:
    with _client(server) as c:
        r = c.post("/v1/dispatch", headers=auth("app02"))
        assert r.status_code == 403
        assert "operator" in r.json()["error"]
        # the operator may, but this server has no vehicle link
        assert c.post("/v1/dispatch", headers=auth("operator")).status_code == 503


def test_isolation_between_applications(server: Server) -> None:
    with _client(server) as c:
        mine = c.post("/v1/requests", json={**GOOD, "ref": "a-parcel"}, headers=auth("app03"))
        assert mine.status_code == 201
        rid = mine.json()["id"]
        assert mine.json()["status"] == "queued"
        assert c.get(f"/v1/requests/{rid}", headers=auth("app03")).json()["ref"] == "a-parcel"
        assert c.get(f"/v1/requests/{rid}", headers=auth("app04")).status_code == 404
        assert c.delete(f"/v1/requests/{rid}", headers=auth("app04")).status_code == 404
        theirs = c.get("/v1/requests", headers=auth("app04")).json()["requests"]
        assert rid not in {x["id"] for x in theirs}
        assert all(x["app"] == "app04" for x in theirs)
        plan = c.get("/v1/plan", headers=auth("app04")).json()
        assert all(s["app"] == "app04" for s in plan["stops"])
        # still there, not cancelled by the other application; the owner may cancel
        assert c.get(f"/v1/requests/{rid}", headers=auth("app03")).json()["status"] != "cancelled"
        gone = c.delete(f"/v1/requests/{rid}", headers=auth("app03"))
        assert gone.status_code == 200
        assert gone.json()["status"] == "cancelled"
        assert c.delete(f"/v1/requests/{rid}", headers=auth("app03")).status_code == 409
        # the operator sees every request
        everyone = c.get("/v1/requests", headers=auth("operator")).json()["requests"]
        assert rid in {x["id"] for x in everyone}


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({k: v for k, v in GOOD.items() if k != "lat"}, "lat"),
        ({**GOOD, "lat": 91}, "lat"),
        ({**GOOD, "lon": "east"}, "lon"),
        ({**GOOD, "payload_kg": 5.0}, "payload_kg"),
        ({**GOOD, "service_s": -1}, "service_s"),
        ({**GOOD, "deadline": "2030-01-01T00:00:00Z"}, "deadline"),
        ({k: v for k, v in GOOD.items() if k != "deadline_in_s"}, "deadline"),
        ({**GOOD, "deadline_in_s": None, "deadline": "2030-01-01T00:00:00"}, "deadline"),
        ({**GOOD, "app": "app06"}, "app"),
    ],
)
def test_bad_body_gets_422_naming_the_field(
    server: Server, body: dict[str, Any], field: str
) -> None:
    with _client(server) as c:
        before = len(c.get("/v1/requests", headers=auth("app05")).json()["requests"])
        r = c.post("/v1/requests", json=body, headers=auth("app05"))
        assert r.status_code == 422, r.text
        assert field in r.json()["error"], r.json()
        after = len(c.get("/v1/requests", headers=auth("app05")).json()["requests"])
    assert after == before


def test_not_json_and_oversized(server: Server) -> None:
    with _client(server) as c:
        r = c.post(
            "/v1/requests",
            content=b"{lat: 1",
            headers={**auth("app05"), "Content-Type": "application/json"},
        )
        assert r.status_code == 422
        big = {**GOOD, "ref": "x" * 100, "pad": "y" * 40000}
        r = c.post("/v1/requests", json=big, headers=auth("app05"))
        assert r.status_code == 413

        def chunks() -> Any:
            for _ in range(40):
                yield b" " * 1000

        r = c.post(
            "/v1/requests",
            content=chunks(),
            headers={**auth("app05"), "Content-Type": "application/json"},
        )
        assert r.status_code == 413
        assert c.get("/v1/requests", headers=auth("app05")).json()["requests"] == []


def test_idempotency_key(server: Server) -> None:
    with _client(server) as c:
        h = {**auth("app06"), "Idempotency-Key": "order-17"}
        first = c.post("/v1/requests", json=GOOD, headers=h)
        again = c.post("/v1/requests", json=GOOD, headers=h)
        assert first.status_code == again.status_code == 201
        assert first.json()["id"] == again.json()["id"]
        assert again.headers.get("idempotent-replayed") == "true"
        other = c.post("/v1/requests", json={**GOOD, "payload_kg": 0.2}, headers=h)
        assert other.status_code == 409
        # the same key of another application is another request
        h7 = {**auth("app07"), "Idempotency-Key": "order-17"}
        assert c.post("/v1/requests", json=GOOD, headers=h7).json()["id"] != first.json()["id"]
        ids = [x["id"] for x in c.get("/v1/requests", headers=auth("app06")).json()["requests"]]
    assert ids == [first.json()["id"]]


def test_queue_limit(server: Server) -> None:
    with _client(server) as c:
        codes = [
            c.post("/v1/requests", json=GOOD, headers=auth("app08")).status_code for _ in range(62)
        ]
    assert codes[:60] == [201] * 60
    assert codes[60:] == [429, 429]


def test_twenty_apps_fifty_concurrent_requests_each(server: Server) -> None:
    names = [f"app{i:02d}" for i in range(10, 20)] + [f"app{i:02d}" for i in range(10)]
    names = [n for n in names if n not in ("app03", "app05", "app06", "app07", "app08")][:15]
    names += ["app03", "app05", "app06", "app07", "app08"]
    assert len(set(names)) == 20

    local = threading.local()
    clients: list[httpx.Client] = []

    def one(job: tuple[str, int]) -> tuple[str, int, str]:
        name, k = job
        if not hasattr(local, "client"):
            local.client = _client(server)
            clients.append(local.client)
        r = local.client.post(
            "/v1/requests",
            json={**GOOD, "ref": f"{name}-{k}"},
            headers={**auth(name), "Idempotency-Key": f"burst-{k}"},
        )
        return name, r.status_code, r.json().get("id", "")

    def burst() -> list[tuple[str, int, str]]:
        # all 1000 at once from 50 client threads (the server sees 50 in flight)
        with ThreadPoolExecutor(max_workers=50) as pool:
            return list(pool.map(one, [(n, k) for n in names for k in range(50)]))

    with _client(server) as c:
        before = {
            n: {x["id"] for x in c.get("/v1/requests", headers=auth(n)).json()["requests"]}
            for n in names
        }
    # make room: the earlier tests' requests of these applications count against the limit
    with _client(server) as c:
        for n in names:
            for rid in before[n]:
                c.delete(f"/v1/requests/{rid}", headers=auth(n))
    results = burst()
    for client in clients:
        client.close()
    assert [code for _, code, _ in results] == [201] * 1000
    ids = [rid for _, _, rid in results]
    assert len(set(ids)) == 1000
    with _client(server) as c:
        for n in names:
            got = c.get("/v1/requests", headers=auth(n)).json()["requests"]
            refs = {x["ref"] for x in got if x["id"] not in before[n]}
            assert refs == {f"{n}-{k}" for k in range(50)}
            assert all(x["app"] == n for x in got)
