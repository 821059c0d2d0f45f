"""``benchmarks/kernel_profile.py``: numba's function names, the map of compiled functions,
``perf script`` parsing and the attribution of samples to functions."""

from __future__ import annotations

import sys
import types
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import numba
import pytest

from tests.helpers import assert_stops_with_one_line, benchmark_script


def script() -> ModuleType:
    """The benchmark script, loaded as a module."""
    return benchmark_script("kernel_profile")


def test_numba_symbols_read_as_dotted_names() -> None:
    mod = script()
    symbol = (
        "_ZN7uavplan7solvers8_kernels20exact_bounded_layers10grow_groupB4v295B54c8tJTIeFIjxB2"
        "IKSgI4CrvSCKg1MMbCQQPKkLTj"
    )
    assert mod.demangle(symbol) == "uavplan.solvers._kernels.exact_bounded_layers.grow_group"
    assert mod.demangle("NRT_incref") == "NRT_incref"


def test_samples_go_to_their_symbol_or_the_function_that_holds_them() -> None:
    mod = script()
    functions = [(0x1000, "a.f"), (0x2000, "a.g")]
    samples = [
        (0x1000, ""),  # first byte of f
        (0x1FFF, ""),  # last before g
        (0x2010, ""),  # in g
        (0x2010, "NRT_decref"),  # a named symbol wins over the map
        (0x0FFF, ""),  # before every function
        (0x3000, ""),  # past g's span
    ]
    counts = mod.attribute(samples, functions, span=0x1000)
    assert counts == {"a.f": 2, "a.g": 1, "NRT_decref": 1, "[unknown]": 2}


def test_perf_script_lines_parse_to_addresses_and_symbols() -> None:
    mod = script()
    text = (
        "     7fe9837fa29b _dl_relocate_object\n"
        " ffffffff81673744 __mmap_region\n"
        "     7fc2f7ddc059 [unknown]\n"
        "\n"
        "not a sample line\n"
        "     7fc2f7ddc069\n"
    )
    assert mod.parse_script(text) == [
        (0x7FE9837FA29B, "_dl_relocate_object"),
        (0xFFFFFFFF81673744, "__mmap_region"),
        (0x7FC2F7DDC059, ""),
        (0x7FC2F7DDC069, ""),
    ]


@pytest.fixture
def probe_module() -> Iterator[ModuleType]:
    """A module named like the package's, holding one freshly compiled (uncached) function."""
    mod = types.ModuleType("uavplan_profile_probe")

    @numba.njit(cache=False)
    def probe_sum(n: int) -> int:
        total = 0
        for i in range(n):
            total += i * i
        return total

    mod.probe_sum = probe_sum  # type: ignore[attr-defined]
    sys.modules[mod.__name__] = mod
    try:
        yield mod
    finally:
        del sys.modules[mod.__name__]


def test_the_function_map_holds_every_compiled_function_with_its_address(
    probe_module: ModuleType, tmp_path: Path
) -> None:
    mod = script()
    assert probe_module.probe_sum(10) == 285
    functions = mod.compiled_functions()
    names = [name for _, name in functions]
    assert any(name.endswith("probe_sum") for name in names), names[-5:]
    assert all(a > 0 for a, _ in functions) and functions == sorted(functions)
    path = tmp_path / "map.txt"
    path.write_text("".join(f"{a:x} {name}\n" for a, name in functions))
    assert mod.read_map(path) == functions


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--seconds", "0"], "--seconds, --frequency, --top and --time-limit: must be positive"),
        (["--time-limit", "-1"], "--seconds, --frequency, --top and --time-limit: must be"),
        (["--method", "nope"], "--method: unknown 'nope'"),
        (["--sizes", "ten"], "--sizes: not a comma-separated list of integers"),
        (["--sizes", "11"], "--sizes: no instances in"),
        (["--only", "nothing"], "--only: no instance of those sizes has such a name"),
    ],
)
def test_bad_arguments_stop_with_one_line(
    args: list[str], message: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    mod = script()
    monkeypatch.setattr(mod.shutil, "which", lambda _: "perf")
    assert_stops_with_one_line(lambda: mod.main(args), message)
