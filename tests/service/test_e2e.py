"""End to end: three applications submit eight requests over HTTP, the operator dispatches,
the simulated vehicle (MAVSDK) flies the sortie over MAVLink, and every request ends
delivered (with its time and met/missed) or deferred with its reason."""

from __future__ import annotations

import json
import time
from pathlib import Path

import httpx

from tests.helpers import EXAMPLES
from tests.service.conftest import start_server, write_config

TOKENS = {
    "parcels": "token-parcels-0123456789abcdef",
    "pharmacy": "token-pharmacy-0123456789abcdef",
    "lab-samples": "token-lab-samples-0123456789abcdef",
    "operator": "token-operator-0123456789abcdef",
}
FINAL = {"delivered", "deferred", "failed", "cancelled"}


def _h(name: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {TOKENS[name]}"}


def test_three_apps_eight_requests_one_sortie(tmp_path: Path) -> None:
    cfg = write_config(
        tmp_path, TOKENS, quiet_s=600, autopilot='connection = "sim"\nsim_speedup = 200'
    )
    srv = start_server(cfg, with_vehicle=True)
    try:
        doc = json.loads((EXAMPLES / "campus_deliveries.json").read_text())
        wps = doc["waypoints"][:7]
        # an eighth parcel too heavy to share the sortie: deferred by the mass rule
        heavy = {**wps[0], "id": "heavy", "payload_kg": 0.9, "deadline_s": 3000, "app": "parcels"}
        c = httpx.Client(base_url=srv.url, timeout=30.0)
        ids: dict[str, str] = {}
        for w in [*wps, heavy]:
            body = {
                "lat": w["lat"],
                "lon": w["lon"],
                "payload_kg": w["payload_kg"],
                "deadline_in_s": w["deadline_s"] + 120,
                "service_s": w.get("service_s", 0),
                "ref": w["id"],
            }
            r = c.post("/v1/requests", json=body, headers=_h(w["app"]))
            assert r.status_code == 201, r.text
            ids[r.json()["id"]] = w["app"]
        assert len(set(ids.values())) == 3

        r = c.post("/v1/dispatch", headers=_h("operator"))
        assert r.status_code == 200, r.text
        sortie = r.json()
        assert sortie["stops"] == 7 and sortie["deferred"] == 1
        assert sortie["firmware"] == "px4"
        # a pickup arriving in flight: the in-flight replan is not available yet, so it waits
        late = c.post(
            "/v1/requests",
            json={
                "lat": wps[1]["lat"],
                "lon": wps[1]["lon"],
                "payload_kg": -0.05,
                "deadline_in_s": 3000,
                "ref": "late-pickup",
            },
            headers=_h("lab-samples"),
        )
        assert late.status_code == 201
        # an application sees its own stops of the flying sortie only
        mine = c.get("/v1/plan", headers=_h("pharmacy")).json()
        assert mine["status"] == "in_flight"
        assert mine["stops"] and {s["app"] for s in mine["stops"]} == {"pharmacy"}

        end = time.monotonic() + 40
        while time.monotonic() < end:
            rows = c.get("/v1/requests", headers=_h("operator")).json()["requests"]
            status = c.get("/v1/status", headers=_h("operator")).json()
            done = all(x["status"] in FINAL for x in rows if x["ref"] != "late-pickup")
            if done and status["mission"] == "idle":
                break
            time.sleep(0.2)
        else:
            raise AssertionError(f"not finished: {[x['status'] for x in rows]}")
        by_ref = {x["ref"]: x for x in rows}
        assert by_ref["late-pickup"]["status"] == "queued"
        assert by_ref["heavy"]["status"] == "deferred"
        assert by_ref["heavy"]["reason"].startswith("mtow")
        for w in wps:
            x = by_ref[w["id"]]
            assert x["status"] == "delivered", x
            assert isinstance(x["met"], bool)
            assert x["delivered_at"] >= x["created"]
            assert x["predicted_arrival"] is not None
            assert x["sortie"] == sortie["sortie"]
        # each application reads only its own outcome
        ids[late.json()["id"]] = "lab-samples"
        for app in ("parcels", "pharmacy", "lab-samples"):
            own = c.get("/v1/requests", headers=_h(app)).json()["requests"]
            assert {x["id"] for x in own} == {i for i, a in ids.items() if a == app}
        events = c.get("/v1/events", headers=_h("operator")).json()["events"]
        kinds = [e["kind"] for e in events]
        skipped = [e for e in events if e["kind"] == "replan_skipped"]
        assert skipped and "start state" in skipped[0]["reason"]
        assert kinds.count("delivered") == 7
        assert kinds.index("takeoff") < kinds.index("delivered") < kinds.index("landed")
        status = c.get("/v1/status", headers=_h("operator")).json()
        assert status["vehicle"]["charge"] < 1.0
        assert status["last_planning_latency_ms"] > 0
    finally:
        srv.stop()
