"""Shared test helpers: data folders, problem builders and the command-line runner."""

from __future__ import annotations

import importlib.util
import io
import json
import os
import shutil
import struct
import subprocess
import sys
from collections.abc import Callable, Iterator
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from uavplan.problem import Problem, problem_from_dict
from uavplan.schedule import Plan, evaluate
from uavplan.tolerances import ENERGY_TOL_WH

DATA = Path(__file__).parent / "data"
EXAMPLES = Path(__file__).parent.parent / "src" / "uavplan" / "examples"


def benchmark_script(name: str) -> ModuleType:
    """The script ``benchmarks/<name>.py``, loaded as a module (benchmarks are not a package)."""
    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location(name, root / "benchmarks" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def assert_stops_with_one_line(main: Callable[[], object], message: str) -> None:
    """``main()`` stops with a one-line message that starts with ``message``."""
    with pytest.raises(SystemExit) as stop:
        main()
    assert str(stop.value).startswith(message) and "\n" not in str(stop.value)


def local_problem(waypoints: list[dict[str, Any]], **drone: Any) -> Problem:
    """A local-frame problem with the quad-1kg profile and drone overrides."""
    return problem_from_dict(
        {
            "name": "test",
            "depot": {"x_m": 0.0, "y_m": 0.0},
            "waypoints": waypoints,
            "drone": {"profile": "quad-1kg", **drone},
        }
    )


@dataclass(frozen=True)
class CliRun:
    """What one ``uavplan`` command did: its exit status and what it printed."""

    code: int
    out: str
    err: str

    def json(self) -> Any:
        """The standard output parsed as JSON."""
        return json.loads(self.out)

    @property
    def error_line(self) -> str:
        """The one line printed on standard error (fails unless there is exactly one)."""
        lines = self.err.strip().splitlines()
        assert len(lines) == 1, self.err
        return lines[0]


def run_cli(*args: str | Path) -> CliRun:
    """Run ``uavplan ARGS`` in this process, capturing standard output and error."""
    from uavplan.cli import main

    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main([str(a) for a in args])
    return CliRun(code, out.getvalue(), err.getvalue())


def run_pure_python(script: str, *args: str | Path, timeout_s: float = 600) -> Any:
    """Run ``script`` (Python source) in a fresh interpreter without numba
    (``UAVPLAN_PURE_PYTHON=1``) and return what it printed, parsed as JSON."""
    env = dict(os.environ, UAVPLAN_PURE_PYTHON="1")
    res = subprocess.run(
        [sys.executable, "-c", script, *(str(a) for a in args)],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout_s,
        check=True,
    )
    return json.loads(res.stdout)


def assert_consistent(problem: Problem, plan: Plan) -> None:
    """The plan is feasible, on the speed levels, and equal to a fresh evaluation."""
    assert plan.feasible, plan.violations
    assert plan.energy_wh <= problem.energy_budget_wh + ENERGY_TOL_WH
    levels = set(problem.drone.speed_levels_ms.tolist())
    assert all(v in levels for v in plan.speeds_ms)
    fresh = evaluate(problem, list(plan.order), list(plan.speeds_ms))
    assert fresh.feasible
    assert (fresh.met, fresh.missed, fresh.skipped) == (plan.met, plan.missed, plan.skipped)
    assert fresh.energy_wh == plan.energy_wh
    assert fresh.legs == plan.legs and fresh.stops == plan.stops
    assert plan.missed == problem.n - plan.met
    assert set(plan.order).isdisjoint(plan.skipped)
    assert len(plan.order) + len(plan.skipped) == problem.n


def assert_exact_equals_brute(problem: Problem) -> None:
    """The exact DP and brute force agree: both optimal, same misses, skips and energy."""
    from uavplan.solvers import solve

    ex = solve(problem, "exact", time_limit_s=30.0)
    bf = solve(problem, "brute", time_limit_s=60.0)
    assert ex.optimal and bf.optimal
    assert (ex.missed, len(ex.skipped)) == (bf.missed, len(bf.skipped))
    assert ex.energy_wh == pytest.approx(bf.energy_wh, rel=1e-9, abs=1e-12)


def ulog_bytes(topics: list[tuple[str, list[tuple[str, str]], list[tuple[float, ...]]]]) -> bytes:
    """A minimal PX4 ULog file, built from the format specification: header, flag bits,
    formats, subscriptions, data messages (each topic: name, (type, field) pairs, rows)."""
    out = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", 0))

    def msg(kind: str, payload: bytes) -> None:
        out.extend(struct.pack("<HB", len(payload), ord(kind)) + payload)

    msg("B", bytes(40))  # compat and incompat flags, appended offsets: none
    codes = {"uint64_t": "Q", "float": "f", "double": "d", "uint16_t": "H"}
    for name, fields, _ in topics:
        msg("F", (name + ":" + "".join(f"{t} {f};" for t, f in fields)).encode())
    for i, (name, _, _) in enumerate(topics):
        msg("A", struct.pack("<BH", 0, i) + name.encode())
    rows = []
    for i, (_, fields, data) in enumerate(topics):
        fmt = "<" + "".join(codes[t] for t, _ in fields)
        for r in data:
            rows.append((int(r[0]), i, struct.pack("<H", i) + struct.pack(fmt, *r)))
    for _, _, payload in sorted(rows, key=lambda x: (x[0], x[1])):
        msg("D", payload)
    return bytes(out)


def hide_package(monkeypatch: pytest.MonkeyPatch, top: str) -> None:
    """Make ``import top`` (and its submodules) fail for this test, as if not installed."""
    for name in list(sys.modules):
        if name == top or name.startswith(f"{top}."):
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, top, None)


def rounded(x: Any, digits: int = 6, drop: tuple[str, ...] = ()) -> Any:
    """A JSON value with every float rounded to ``digits`` and the keys in ``drop`` left
    out, to compare documents written on different machines."""
    if isinstance(x, float):
        return round(x, digits)
    if isinstance(x, list):
        return [rounded(v, digits, drop) for v in x]
    if isinstance(x, dict):
        return {k: rounded(v, digits, drop) for k, v in x.items() if k not in drop}
    return x


def _chromium() -> str | None:
    """Debian's chromium (or ``UAVPLAN_CHROMIUM``), None when there is none."""
    env = os.environ.get("UAVPLAN_CHROMIUM")
    if env:
        return env
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


CHROMIUM = _chromium()
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def chromium_context(profile: Path, width: int) -> Iterator[Any]:
    """A headless Chromium context (playwright, persistent ``profile`` folder), ``width`` x
    800 pixels; skips the test when there is no chromium or no playwright."""
    if CHROMIUM is None:
        pytest.skip("no chromium found (apt-get install chromium, or set UAVPLAN_CHROMIUM)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    with sync_api.sync_playwright() as pw:
        # playwright passes --headless and --user-data-dir itself
        context = pw.chromium.launch_persistent_context(
            str(profile),
            executable_path=CHROMIUM,
            headless=True,
            args=[f for f in FLAGS if f != "--headless"],
            viewport={"width": width, "height": 800},
        )
        yield context
        context.close()
