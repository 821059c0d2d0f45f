"""A real service process on 127.0.0.1 (ephemeral port) for the HTTP tests, and tokens."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from uavplan.service.tokens import token_sha256

pytest.importorskip("fastapi")
pytest.importorskip("uvicorn")
pytest.importorskip("httpx")

SRC = Path(__file__).resolve().parents[2] / "src"
START_TIMEOUT_S = 600.0
"""Seconds a started service has to print its address. The first start after an install
compiles the solver kernels before it listens: over five minutes on some 2-core machines
(docs/performance.md, "Start-up"); later starts load them from numba's cache in about a
second."""


def write_config(
    folder: Path,
    apps: dict[str, str],
    operators: tuple[str, ...] = ("operator",),
    extra_service: str = "",
    quiet_s: float = 0.2,
    autopilot: str = 'connection = "sim"\nsim_speedup = 200',
) -> Path:
    """A config in ``folder`` with these applications (name -> token) on port 0."""
    blocks = []
    for name, token in apps.items():
        op = "\noperator = true" if name in operators else ""
        blocks.append(f'[[apps]]\nname = "{name}"\ntoken_sha256 = "{token_sha256(token)}"{op}\n')
    text = textwrap.dedent(
        f"""\
        [service]
        listen = "127.0.0.1:0"
        journal = "journal.sqlite3"
        quiet_s = {quiet_s}
        plan_time_limit_s = 0.3
        {extra_service}

        [drone]
        depot = {{ lat = 52.19826, lon = 0.12056 }}
        drone = "quad-1kg"

        [autopilot]
        """
    )
    path = folder / "service.toml"
    path.write_text(text + autopilot + "\n\n" + "\n".join(blocks), encoding="utf-8")
    return path


@dataclass
class Server:
    """A running service process."""

    proc: subprocess.Popen[str]
    url: str

    def kill9(self) -> None:
        """SIGKILL, no clean-up."""
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)

    def stop(self) -> None:
        """SIGTERM, then SIGKILL after 10 s."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        if self.proc.stdout is not None:
            self.proc.stdout.close()


def start_server(config: Path, with_vehicle: bool = False) -> Server:
    """Start ``uavplan serve`` (optionally without a vehicle link) and wait for its address."""
    code = (
        "import sys; from pathlib import Path;"
        "from uavplan.service.config import load_config;"
        "from uavplan.service.runner import serve;"
        f"serve(load_config(Path(sys.argv[1])), with_vehicle={with_vehicle})"
    )
    env = dict(os.environ)
    env["PYTHONPATH"] = str(SRC) + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.Popen(
        [sys.executable, "-c", code, str(config)],
        stdout=subprocess.PIPE,
        stderr=None,
        text=True,
        env=env,
        cwd=str(config.parent),
    )
    assert proc.stdout is not None
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        if line.startswith("listening on "):
            return Server(proc, line.split()[-1].strip())
    proc.kill()
    proc.wait(5)
    raise AssertionError("the service did not start")


TOKENS = {f"app{i:02d}": f"token-of-app{i:02d}-{'x' * 20}" for i in range(20)}
TOKENS["operator"] = "token-of-the-operator-" + "y" * 20


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """One service without a vehicle link for the API tests of a module."""
    folder = tmp_path_factory.mktemp("service")
    cfg = write_config(folder, TOKENS, extra_service="max_queued_per_app = 60", quiet_s=30)
    srv = start_server(cfg)
    yield srv
    srv.stop()


def auth(name: str) -> dict[str, str]:
    """The Authorization header of application ``name``."""
    return {"Authorization": f"Bearer {TOKENS[name]}"}
