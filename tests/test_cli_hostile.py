"""Hostile problem files fed to the command line: whatever the file holds, the command ends
with exit status 0, or 2 and exactly one line on standard error; never a traceback."""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from uavplan.cli import main

LOCAL: dict[str, Any] = {
    "name": "hostile",
    "depot": {"x_m": 0, "y_m": 0},
    "waypoints": [
        {"id": "A", "x_m": 300, "y_m": 100, "payload_kg": 0.2, "deadline_s": 120, "app": "food"},
        {"id": "B", "x_m": -200, "y_m": 400, "payload_kg": -0.1, "deadline_s": 300, "app": "med"},
        {
            "id": "C",
            "x_m": 100,
            "y_m": -500,
            "payload_kg": 0.1,
            "deadline_s": 200,
            "app": "food",
            "service_s": 5,
        },
    ],
    "drone": {"profile": "quad-1kg", "initial_charge": 0.8, "v_max_ms": 10.0},
}
WGS84: dict[str, Any] = {
    "name": "hostile-wgs84",
    "depot": {"lat": 52.2, "lon": 0.12},
    "waypoints": [
        {"id": "A", "lat": 52.203, "lon": 0.121, "payload_kg": 0.2, "deadline_s": 150, "app": "x"},
        {"id": "B", "lat": 52.198, "lon": 0.125, "payload_kg": 0.1, "deadline_s": 250, "app": "y"},
    ],
    "drone": "quad-1kg",
}


class Raw:
    """A value written into the file verbatim (JSON text json.dumps cannot produce)."""

    def __init__(self, text: str) -> None:
        self.text = text


ODD_TEXT = st.sampled_from(
    [
        "\ud800",
        "a\udfffb",
        "",
        "   ",
        "a,b",
        "x\ny",
        "\u202eevil",
        "\u200b",
        "e\u0301",
        "\x00",
        "🚁📦",
        "depot",
        "A",
        "x" * 5000,
    ]
)
SAME_KIND_NUMBER = st.one_of(
    st.sampled_from([0, 0.0, -0.0, 1, 1e-300, 1e11, 1e12, 1e13, 2e7, 9.9e6, 91, 181, -181]),
    st.floats(-1e3, 1e3, allow_nan=False),
    st.integers(-(10**6), 10**6),
)
HOSTILE_VALUE = st.one_of(
    st.sampled_from(
        [
            None,
            True,
            False,
            0,
            -1,
            1e308,
            -1e308,
            5e-324,
            2**63,
            10**400,
            -(10**400),
            [],
            {},
            [1, 2],
            {"value": 1},
            "5",
            "quad-1kg",
        ]
    ),
    st.sampled_from(["NaN", "Infinity", "-Infinity", "1e400", "9" * 400, "-0"]).map(Raw),
    st.integers(1, 3000).map(lambda d: Raw("[" * d + "]" * d)),
    st.integers(1, 3000).map(lambda d: Raw('{"a": ' * d + "1" + "}" * d)),
    st.floats(allow_nan=False, allow_infinity=False),
    st.integers(),
    ODD_TEXT,
)


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix] if prefix else []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, (*prefix, i))
    return out


def _parent(doc: Any, path: tuple[Any, ...]) -> Any:
    node = doc
    for k in path[:-1]:
        node = node[k]
    return node


@st.composite
def hostile_docs(draw: st.DrawFn) -> str:
    """A problem file's text: a valid problem with a few random mutations."""
    doc = json.loads(json.dumps(draw(st.sampled_from([LOCAL, WGS84]))))
    raws: dict[str, str] = {}
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(doc)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = _parent(doc, path)
        action = draw(st.sampled_from(["delete", "replace", "tweak", "tweak", "rename", "add"]))
        current = parent[path[-1]]
        if action == "tweak" and isinstance(current, int | float) and not isinstance(current, bool):
            parent[path[-1]] = draw(SAME_KIND_NUMBER)
        elif action == "tweak" and isinstance(current, str):
            parent[path[-1]] = draw(ODD_TEXT)
        elif action == "delete":
            del parent[path[-1]]
        elif action == "rename" and isinstance(parent, dict):
            parent[draw(ODD_TEXT)] = parent.pop(path[-1])
        elif action == "add" and isinstance(parent, dict):
            parent[draw(st.sampled_from(["x_m", "lat", "extra", "id", "battery_mah"]))] = 1
        else:
            value = draw(HOSTILE_VALUE)
            if isinstance(value, list | dict):
                value = json.loads(json.dumps(value))  # a fresh copy: never a shared object
            if isinstance(value, Raw):
                marker = f"@@raw{len(raws)}@@"
                raws[f'"{marker}"'] = value.text
                value = marker
            parent[path[-1]] = value
    text = json.dumps(doc)
    for marker, raw in raws.items():
        text = text.replace(marker, raw)
    if draw(st.integers(0, 9)) == 0:  # now and then, a cut-off file
        text = text[: draw(st.integers(0, len(text)))]
    return text


def run_in_process(args: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)
    return code, out.getvalue(), err.getvalue()


def check_outcome(code: int, out: str, err: str, as_json: bool) -> None:
    assert "Traceback" not in err
    assert code in (0, 2), (code, err)
    if code == 2:
        assert err.count("\n") == 1 and err.startswith("error: "), err
    elif as_json:

        def refuse(name: str) -> None:
            raise AssertionError(f"{name} in the JSON written")

        json.loads(out, parse_constant=refuse)


@given(hostile_docs(), st.sampled_from(["plan", "plan-json", "evaluate", "evaluate-table"]))
@settings(max_examples=80)
def test_mutated_problem_files_never_crash_the_cli(text: str, command: str) -> None:
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "p.json"
        f.write_text(text, encoding="utf-8", errors="surrogatepass")
        out_file = Path(d) / "plan.json"
        if command.startswith("plan"):
            args = ["plan", str(f), "--method", "greedy", "-o", str(out_file)]
            as_json = command == "plan-json"
        else:
            args = ["evaluate", str(f), "--order", "A,B", "--speeds", "5"]
            as_json = command == "evaluate"
        if as_json:
            args.append("--json")
        code, out, err = run_in_process(args)
        check_outcome(code, out, err, as_json)
        if code == 2:
            assert not out_file.exists()  # nothing half-written


HOSTILE_FILES = {
    "deep": '{"name": "x", "waypoints": ' + "[" * 100_000 + "]" * 100_000 + "}",
    "surrogate-and-huge-int": json.dumps(
        {**LOCAL, "waypoints": [{**LOCAL["waypoints"][0], "id": "\ud800"}]}
    ).replace('"deadline_s": 120', '"deadline_s": ' + "9" * 400),
}


def test_hostile_files_through_a_real_process() -> None:
    with tempfile.TemporaryDirectory() as d:
        for name, text in HOSTILE_FILES.items():
            f = Path(d) / f"{name}.json"
            f.write_text(text, encoding="utf-8", errors="surrogatepass")
            res = subprocess.run(
                [sys.executable, "-m", "uavplan", "plan", str(f), "--method", "greedy"],
                capture_output=True,
                text=True,
                timeout=300,
                check=False,
            )
            check_outcome(res.returncode, res.stdout, res.stderr, as_json=False)
            assert res.returncode == 2, (name, res.stderr)


@given(hostile_docs())
@settings(max_examples=2)
def test_mutated_problem_files_through_a_real_process(text: str) -> None:
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "p.json"
        f.write_text(text, encoding="utf-8", errors="surrogatepass")
        res = subprocess.run(
            [sys.executable, "-m", "uavplan", "plan", str(f), "--method", "greedy", "--json"],
            capture_output=True,
            text=True,
            timeout=300,
            check=False,
        )
        check_outcome(res.returncode, res.stdout, res.stderr, as_json=True)
