"""The compiled kernels' on-disk cache is keyed by the kernel sources as a whole
(:mod:`uavplan._jit`): a kernel cached from other sources is compiled again."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from uavplan._jit import HAVE_NUMBA, sources_digest


def fake_package(root: Path) -> Path:
    """A small package ``pkgx``: a kernel module, a module of constants it imports, a
    subpackage module imported by name, and a command-line module no kernel imports."""
    pkg = root / "pkgx"
    (pkg / "sub").mkdir(parents=True)
    files = {
        "__init__.py": "",
        "_jit.py": "def jit(f):\n    return f\n",
        "kern.py": (
            "from pkgx._jit import jit\nfrom pkgx.consts import X\nfrom pkgx.sub import m\n\n"
            "@jit\ndef f(x):\n    return x + X + m.Y\n"
        ),
        "consts.py": "X = 1\n",
        "sub/__init__.py": "",
        "sub/m.py": "Y = 2\n",
        "cli.py": "from pkgx._jit import jit\nfrom pkgx.kern import X\n",
    }
    for name, text in files.items():
        (pkg / name).write_text(text)
    return pkg


def test_the_digest_follows_the_kernel_modules_and_what_they_import(tmp_path: Path) -> None:
    pkg = fake_package(tmp_path)
    before = sources_digest(pkg)
    assert sources_digest(pkg) == before  # deterministic
    (pkg / "cli.py").write_text("from pkgx._jit import jit\nfrom pkgx.kern import X\n# more\n")
    assert sources_digest(pkg) == before  # it compiles nothing, and no kernel imports it
    for name, text in (
        ("consts.py", "X = 3\n"),
        ("sub/m.py", "Y = 5\n"),
        ("kern.py", "#\n@jit\ndef f(x):\n    return x\n"),
    ):
        old = (pkg / name).read_text()
        (pkg / name).write_text(text)
        assert sources_digest(pkg) != before, name
        (pkg / name).write_text(old)
        assert sources_digest(pkg) == before, name


DRIVER = """
import json, sys
import uavplan._jit as j
if sys.argv[1] == "other":
    j._digest = lambda: "other sources"
sys.path.insert(0, sys.argv[2])
import kmod
cold = j.cache_is_cold(kmod.f)
value = kmod.f(1.5)
stats = kmod.f.stats
print(json.dumps({"cold": cold, "value": value, "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values())}))
"""


def run_driver(tmp_path: Path, which: str) -> dict[str, object]:
    """Run the driver in a fresh interpreter with its own numba cache; its JSON line."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    env.pop("UAVPLAN_PURE_PYTHON", None)
    res = subprocess.run(
        [sys.executable, "-c", DRIVER, which, str(tmp_path / "mods")],
        capture_output=True, text=True, env=env, timeout=120, check=False,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    out: dict[str, object] = json.loads(res.stdout.strip().splitlines()[-1])
    return out


@pytest.mark.skipif(not HAVE_NUMBA, reason="the cache is numba's")
def test_a_kernel_cached_from_other_sources_is_compiled_again(tmp_path: Path) -> None:
    (tmp_path / "mods").mkdir()
    (tmp_path / "mods" / "kmod.py").write_text(
        textwrap.dedent(
            """
            from uavplan._jit import jit

            @jit
            def f(x):
                return 2.0 * x + 1.0
            """
        )
    )
    first = run_driver(tmp_path, "same")
    assert first == {"cold": True, "value": 4.0, "hits": 0, "misses": 1}
    again = run_driver(tmp_path, "same")  # same sources: loaded from the cache
    assert again == {"cold": False, "value": 4.0, "hits": 1, "misses": 0}
    other = run_driver(tmp_path, "other")  # the kernel file unchanged, the others not
    assert other == {"cold": True, "value": 4.0, "hits": 0, "misses": 1}


RUNS = """
import json, sys
from uavplan.flight.planning import with_timing
from uavplan.problem import load_problem
from uavplan.solvers import kernels_compiled, kernels_of, solve
method, timing, path = sys.argv[1:4]
problem = load_problem(path)
if timing == "flight":
    problem = with_timing(problem, "flight", "ardupilot")
solve(problem, method, time_limit_s=60.0)
kernels = kernels_of(method, problem.n, timing)
print(json.dumps({"names": [k.__name__ for k in kernels],
                  "ran": [bool(k.signatures) for k in kernels],
                  "compiled": kernels_compiled(method, problem.n, timing)}))
"""


@pytest.mark.skipif(not HAVE_NUMBA, reason="compiled kernels are numba's")
@pytest.mark.parametrize(
    ("method", "timing", "n", "must"),
    [
        ("exact", "cruise", 10, "exact_bounded_kernel"),
        ("exact", "cruise", 6, "exact_bounded_kernel"),
        ("exact", "flight", 6, "exact_kernel"),
        ("auto", "cruise", 10, "ils_kernel"),
        ("ils", "cruise", 10, "ils_kernel"),
        ("anneal", "cruise", 8, "anneal_kernel"),
        ("greedy", "cruise", 8, "greedy_kernel"),
        ("brute", "cruise", 6, "brute_kernel"),
    ],
)
def test_the_kernels_a_method_is_said_to_run_are_those_it_runs(
    method: str, timing: str, n: int, must: str
) -> None:
    # in a fresh interpreter, after one solve every kernel the "compiling" notice checks has
    # been compiled or loaded, and so the notice would not show again
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "paper" / f"n{n:02d}" / "M_C3.json"
    res = subprocess.run(
        [sys.executable, "-c", RUNS, method, timing, str(path)],
        capture_output=True, text=True, timeout=900, check=False,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert must in out["names"]
    assert all(out["ran"]), out
    assert out["compiled"] is True
