"""Figures of the planning service (``uavplan serve``), printed as tables.

1. Planning latency inside the service for a 10-request batch (median, p95): the call the
   planner loop makes when a batch closes (load choice + ``uavplan.solve``), on random
   batches around the campus depot.
2. Intake requests per second with the journal on (SQLite WAL, synchronous=FULL, group
   commit): a real service process on 127.0.0.1, many client threads posting at once.
3. Replan latency: between sorties (what one sortie left behind, planned again after it
   lands), and in flight: (a) ``plan_sortie`` from a start state part-way along a planned
   10-request sortie with one new pickup (planning only); (b) in the running service with
   the simulated vehicle, the whole in-flight replan of each zero-payload visit posted
   during the demo's flight: planning, then pause -> upload -> set current -> resume over
   MAVLink (the ``replan`` events' ``total_ms``, ``latency_ms`` and ``upload_ms``).
4. The end-to-end demo's timeline: three applications submit the campus example's eight
   requests, the operator dispatches, the simulated vehicle flies it, visits arrive in
   flight; every event with its service time (scaled by ``sim_speedup``) and wall time.

Run: ``PYTHONPATH=src python3 benchmarks/service_latency.py [--batches 20] [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from rich.console import Console
from rich.progress import track
from rich.table import Table

from uavplan.service.config import config_from_dict
from uavplan.service.sortie import StartState, plan_sortie
from uavplan.service.tokens import token_sha256

DEPOT = (52.19826, 0.12056)
EXAMPLE = Path(__file__).resolve().parents[1] / "src" / "uavplan" / "examples"
console = Console()


def percentile(xs: list[float], q: float) -> float:
    """The q-th percentile (0..100), linear interpolation."""
    return float(np.percentile(np.asarray(xs), q))


def random_batch(rng: np.random.Generator, n: int, now: float, k0: int = 0) -> list[dict[str, Any]]:
    """``n`` requests within ~1.5 km of the depot: payload 0.02-0.12 kg, deadline 5-20 min."""
    rows = []
    for i in range(n):
        r_m = rng.uniform(200, 1500)
        a = rng.uniform(0, 2 * np.pi)
        rows.append(
            {
                "id": f"r{k0 + i}",
                "app": f"app{i % 3}",
                "lat": DEPOT[0] + r_m * np.sin(a) / 111_320.0,
                "lon": DEPOT[1] + r_m * np.cos(a) / (111_320.0 * np.cos(np.radians(DEPOT[0]))),
                "payload_kg": float(rng.uniform(0.02, 0.12)),
                "deadline": now + float(rng.uniform(300, 1200)),
                "service_s": 0.0,
                "created": now - n + i,
            }
        )
    return rows


def planning_latency(batches: int, limit_s: float, method: str) -> dict[str, float]:
    """Median and p95 (ms) of :func:`plan_sortie` on ``batches`` random 10-request batches."""
    cfg = config_from_dict({"service": {"plan_time_limit_s": limit_s, "method": method}})
    rng = np.random.default_rng(12)
    now = time.time()
    plan_sortie(random_batch(rng, 10, now), cfg, StartState(now, 1.0))  # warm the kernels
    ms = []
    for _ in track(range(batches), description=f"planning ({method}, {limit_s:g} s)"):
        sp = plan_sortie(random_batch(rng, 10, now), cfg, StartState(now, 1.0))
        ms.append(sp.latency_ms)
    return {"median_ms": statistics.median(ms), "p95_ms": percentile(ms, 95), "n": batches}


def replan_between_sorties(batches: int) -> dict[str, float]:
    """Latency (ms) of planning what a full sortie left behind (16 requests, 12 stops max)."""
    cfg = config_from_dict({"service": {"plan_time_limit_s": 1.0}})
    rng = np.random.default_rng(7)
    now = time.time()
    ms = []
    left = []
    for _ in track(range(batches), description="replan between sorties"):
        rows = random_batch(rng, 16, now)
        first = plan_sortie(rows, cfg, StartState(now, 1.0))
        rest = [r for r, _ in first.deferred]
        left.append(len(rest))
        if rest:
            again = plan_sortie(rest, cfg, StartState(now + 1200, 1.0))
            ms.append(again.latency_ms)
    return {
        "median_ms": statistics.median(ms) if ms else float("nan"),
        "p95_ms": percentile(ms, 95) if ms else float("nan"),
        "left_median": statistics.median(left),
    }


def replan_in_flight(batches: int) -> dict[str, float]:
    """Latency (ms) of :func:`plan_sortie` in flight: a 10-request sortie planned at the
    depot, flown to half-way along its route (position on the leg after its middle stop,
    energy used as planned, parcels dropped so far no longer on board), and a new pickup."""
    cfg = config_from_dict({"service": {"plan_time_limit_s": 1.0}})
    rng = np.random.default_rng(9)
    now = time.time()
    ms = []
    for _ in track(range(batches + 1), description="replan in flight"):
        rows = random_batch(rng, 10, now)
        first = plan_sortie(rows, cfg, StartState(now, 1.0))
        if first.plan is None or len(first.plan.stops) < 2:
            continue
        plan = first.plan
        k = len(plan.stops) // 2
        done = {s.id for s in plan.stops[:k]}
        ahead = list(plan.stops[k:])
        by_id = {r["id"]: r for r in first.loaded}
        here = by_id[plan.stops[k - 1].id]
        used = sum(leg.energy_wh + leg.hover_energy_wh for leg in plan.legs[:k])
        carried = sum(-s.payload_kg for s in plan.stops[:k] if s.payload_kg < 0)
        bays = {w.id: w.bay for w in plan.problem.waypoints if w.bay is not None}
        on_board = tuple(s.id for s in ahead if s.payload_kg > 0)
        t = now + plan.stops[k - 1].arrive_s
        new = {**random_batch(rng, 1, t, k0=900)[0], "payload_kg": -0.05}
        start = StartState(
            t,
            1.0 - used / cfg.drone.battery_wh,
            position=(float(here["lat"]), float(here["lon"])),
            on_board=on_board,
            energy_wh=cfg.drone.battery_wh - used,
            carried_kg=carried,
            bays={i: bays[i] for i in on_board if i in bays},
            ahead=tuple(s.id for s in ahead if s.payload_kg <= 0),
        )
        cand = [r for r in first.loaded if r["id"] not in done] + [new]
        sp = plan_sortie(cand, cfg, start)
        if len(ms) < batches + 1:
            ms.append(sp.latency_ms)
    ms = ms[1:]  # the first one warms the kernels
    return {
        "median_ms": statistics.median(ms) if ms else float("nan"),
        "p95_ms": percentile(ms, 95) if ms else float("nan"),
        "n": len(ms),
    }


# -- a real service process ---------------------------------------------------------------


def start_service(folder: Path, tokens: dict[str, str], autopilot: str, quiet_s: float) -> Any:
    """Start ``uavplan serve`` on 127.0.0.1 (ephemeral port); returns (process, url)."""
    apps = "\n".join(
        f'[[apps]]\nname = "{n}"\ntoken_sha256 = "{token_sha256(t)}"\n'
        + ("operator = true\n" if n == "operator" else "")
        for n, t in tokens.items()
    )
    cfg = folder / "service.toml"
    cfg.write_text(
        f'[service]\nlisten = "127.0.0.1:0"\njournal = "journal.sqlite3"\nquiet_s = {quiet_s}\n'
        f"max_queued_per_app = 100000\nplan_time_limit_s = 1.0\n\n[autopilot]\n{autopilot}\n\n"
        + apps
    )
    with_vehicle = "sim" in autopilot
    code = (
        "import sys; from pathlib import Path;"
        "from uavplan.service.config import load_config;"
        "from uavplan.service.runner import serve;"
        f"serve(load_config(Path(sys.argv[1])), with_vehicle={with_vehicle})"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code, str(cfg)],
        stdout=subprocess.PIPE,
        text=True,
        cwd=str(folder),
        env=dict(os.environ),
    )
    assert proc.stdout is not None
    end = time.monotonic() + 60
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if line.startswith("listening on "):
            return proc, line.split()[-1]
        if not line:
            break
    proc.kill()
    raise SystemExit("the service did not start")


def stop_service(proc: Any) -> None:
    """SIGTERM, then SIGKILL after 10 s."""
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


def intake(threads: int, per_thread: int) -> dict[str, float]:
    """Requests per second acknowledged (201, durable) by a real service process."""
    tokens = {f"app{i:02d}": f"bench-token-{i:02d}-" + "z" * 16 for i in range(20)}
    with tempfile.TemporaryDirectory() as tmp:
        proc, url = start_service(Path(tmp), tokens, 'connection = "sim"', quiet_s=3600)
        try:
            names = list(tokens)
            body = {"lat": 52.2, "lon": 0.121, "payload_kg": 0.1, "deadline_in_s": 900}
            codes: list[int] = []
            lock = threading.Lock()

            def client(i: int) -> None:
                h = {"Authorization": f"Bearer {tokens[names[i % len(names)]]}"}
                with httpx.Client(base_url=url, timeout=30) as c:
                    mine = [
                        c.post("/v1/requests", json=body, headers=h).status_code
                        for _ in range(per_thread)
                    ]
                with lock:
                    codes.extend(mine)

            with httpx.Client(base_url=url) as c:  # serial, one client
                h = {"Authorization": f"Bearer {tokens[names[0]]}"}
                t0 = time.perf_counter()
                for _ in range(200):
                    c.post("/v1/requests", json=body, headers=h)
                serial = 200 / (time.perf_counter() - t0)
            ts = [threading.Thread(target=client, args=(i,)) for i in range(threads)]
            t0 = time.perf_counter()
            for t in ts:
                t.start()
            for t in ts:
                t.join()
            wall = time.perf_counter() - t0
        finally:
            stop_service(proc)
    ok = sum(1 for c in codes if c == 201)
    return {"serial_rps": serial, "concurrent_rps": ok / wall, "ok": ok, "sent": len(codes)}


def demo_timeline(
    speedup: float, visits: int = 5
) -> tuple[list[dict[str, Any]], float, dict[str, Any]]:
    """Fly the campus example through the service, posting ``visits`` zero-payload visits
    during the flight (each replans it in flight); returns its events and the wall time."""
    tokens = {
        "parcels": "bench-parcels-" + "p" * 16,
        "pharmacy": "bench-pharmacy-" + "q" * 16,
        "lab-samples": "bench-lab-" + "r" * 16,
        "operator": "bench-operator-" + "s" * 16,
    }
    doc = json.loads((EXAMPLE / "campus_deliveries.json").read_text())
    with tempfile.TemporaryDirectory() as tmp:
        proc, url = start_service(
            Path(tmp), tokens, f'connection = "sim"\nsim_speedup = {speedup}', quiet_s=3600
        )
        try:
            with httpx.Client(base_url=url, timeout=60) as c:
                t0 = time.perf_counter()
                for w in doc["waypoints"]:
                    body = {
                        "lat": w["lat"],
                        "lon": w["lon"],
                        "payload_kg": w["payload_kg"],
                        "deadline_in_s": w["deadline_s"],
                        "service_s": w.get("service_s", 0),
                        "ref": w["id"],
                    }
                    h = {"Authorization": f"Bearer {tokens[w['app']]}"}
                    assert c.post("/v1/requests", json=body, headers=h).status_code == 201
                op = {"Authorization": f"Bearer {tokens['operator']}"}
                dispatch = c.post("/v1/dispatch", headers=op).json()
                rng = np.random.default_rng(3)
                for i in range(visits):
                    time.sleep(60.0 / speedup)  # a minute of service time apart
                    w = doc["waypoints"][int(rng.integers(len(doc["waypoints"])))]
                    body = {
                        "lat": w["lat"] + float(rng.uniform(-0.002, 0.002)),
                        "lon": w["lon"] + float(rng.uniform(-0.003, 0.003)),
                        "payload_kg": 0.0,
                        "deadline_in_s": 1800,
                        "ref": f"visit-{i}",
                    }
                    h = {"Authorization": f"Bearer {tokens['lab-samples']}"}
                    assert c.post("/v1/requests", json=body, headers=h).status_code == 201
                while time.perf_counter() - t0 < 600:
                    if c.get("/v1/status", headers=op).json()["mission"] == "idle":
                        break
                    time.sleep(0.2)
                wall = time.perf_counter() - t0
                events = c.get("/v1/events", headers=op).json()["events"]
                rows = c.get("/v1/requests", headers=op).json()["requests"]
        finally:
            stop_service(proc)
    return events, wall, {"dispatch": dispatch, "requests": rows}


def main() -> None:
    """Measure and print."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--batches", type=int, default=20)
    ap.add_argument("--quick", action="store_true", help="fewer batches, a faster demo")
    ap.add_argument("--speedup", type=float, default=50.0)
    args = ap.parse_args()
    batches = 5 if args.quick else args.batches

    t = Table(title="Planning latency, 10-request batch (plan_sortie: load choice + solve)")
    for col in ("method", "time limit s", "median ms", "p95 ms", "batches"):
        t.add_column(col)
    for method, limit in (("auto", 1.0), ("auto", 0.3), ("anneal", 0.3), ("greedy", 0.3)):
        r = planning_latency(batches, limit, method)
        t.add_row(method, f"{limit:g}", f"{r['median_ms']:.1f}", f"{r['p95_ms']:.1f}", str(r["n"]))
    console.print(t)

    r = replan_between_sorties(batches)
    t = Table(title="Replan latency")
    for col in ("case", "median ms", "p95 ms", "note"):
        t.add_column(col)
    t.add_row(
        "between sorties",
        f"{r['median_ms']:.1f}",
        f"{r['p95_ms']:.1f}",
        f"16 requests, 12 stops a sortie; median {r['left_median']:.0f} left for the next",
    )
    r = replan_in_flight(batches)
    t.add_row(
        "in flight: plan_sortie",
        f"{r['median_ms']:.1f}",
        f"{r['p95_ms']:.1f}",
        f"10-request sortie, half flown, one new pickup; {r['n']} cases",
    )
    console.print(t)

    r = intake(threads=32, per_thread=25 if args.quick else 60)
    t = Table(title="Intake with the journal on (WAL, synchronous=FULL, group commit)")
    for col in ("clients", "requests/s", "acknowledged"):
        t.add_column(col)
    t.add_row("1 (serial)", f"{r['serial_rps']:.0f}", "200")
    t.add_row("32 threads", f"{r['concurrent_rps']:.0f}", f"{r['ok']} of {r['sent']}")
    console.print(t)

    events, wall, extra = demo_timeline(args.speedup)
    t0 = json_time(events[0]["t"])
    t = Table(title=f"End-to-end demo timeline (sim_speedup {args.speedup:g}; wall {wall:.1f} s)")
    for col in ("service s", "wall s", "event", "detail"):
        t.add_column(col)
    for e in events:
        s = json_time(e["t"]) - t0
        detail = {k: v for k, v in e.items() if k not in ("id", "t", "kind")}
        t.add_row(f"{s:.1f}", f"{s / args.speedup:.2f}", e["kind"], json.dumps(detail))
    console.print(t)
    replans = [e for e in events if e["kind"] == "replan"]
    if replans:
        t = Table(title="In-flight replan inside the service (simulated vehicle over MAVLink)")
        for col in ("part", "median ms", "p95 ms", "replans"):
            t.add_column(col)
        for key, what in (
            ("latency_ms", "planning (plan_sortie)"),
            ("upload_ms", "pause -> upload -> set current -> resume"),
            ("total_ms", "pause to resumed mission, with bookkeeping"),
        ):
            xs = [float(e[key]) for e in replans]
            t.add_row(
                what, f"{statistics.median(xs):.1f}", f"{percentile(xs, 95):.1f}", str(len(xs))
            )
        console.print(t)
    d = extra["dispatch"]
    met = sum(1 for x in extra["requests"] if x.get("met") is True)
    delivered = sum(1 for x in extra["requests"] if x["status"] == "delivered")
    console.print(
        f"dispatch: {d.get('stops')} stops, {d.get('items')} items uploaded in"
        f" {d.get('upload_ms', float('nan')):.1f} ms after planning"
        f" {d.get('planning_latency_ms', float('nan')):.0f} ms;"
        f" delivered {delivered} of {len(extra['requests'])}, deadlines met {met}"
    )
    for x in extra["requests"]:
        if x["status"] != "delivered":
            console.print(f"{x['ref']}: {x['status']} ({x.get('reason')})")


def json_time(iso: str) -> float:
    """ISO 8601 UTC (``...Z``) -> epoch seconds."""
    from datetime import datetime

    return datetime.fromisoformat(iso.replace("Z", "+00:00")).timestamp()


if __name__ == "__main__":
    main()
