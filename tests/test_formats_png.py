"""``uavplan plan --png``: the route and charts drawn with matplotlib."""

from __future__ import annotations

from pathlib import Path

import pytest

import uavplan
from tests.helpers import EXAMPLES, hide_package, run_cli
from uavplan.cli import main
from uavplan.formats.png import draw
from uavplan.problem import Problem

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("example", ["campus_deliveries.json", "five_stops_local.json"])
def test_plan_png(example: str, tmp_path: Path) -> None:
    out = tmp_path / "plan.png"
    assert main(["plan", str(EXAMPLES / example), "--method", "greedy", "--png", str(out)]) == 0
    data = out.read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 30000
    assert [p.name for p in tmp_path.iterdir()] == ["plan.png"]  # no temporary left


def test_png_draws_one_marker_per_stop(campus: Problem) -> None:
    plan = uavplan.solve(campus, "exact")
    fig = draw(plan)
    route = fig.axes[0]
    # depot, one collection per stop, one per skipped waypoint
    assert len(route.collections) == 1 + len(plan.stops) + len(plan.skipped)
    assert len(route.lines) == len(plan.legs)
    assert len(fig.axes) == 4


def test_png_unwritable(tmp_path: Path) -> None:
    out = tmp_path / "no-such-dir" / "p.png"
    res = run_cli(
        "plan", str(EXAMPLES / "five_stops_local.json"), "--method", "greedy", "--png", str(out)
    )
    assert res.code == 2
    err = res.err
    assert "cannot write" in err and err.count("\n") == 1


@pytest.mark.parametrize(
    ("module", "fmt", "extra"),
    [("plotly", "html", "uavplan[html]"), ("matplotlib", "png", "uavplan[plot]")],
)
def test_missing_optional_package_names_the_extra(
    module: str, fmt: str, extra: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    hide_package(monkeypatch, module)  # import raises ImportError
    out = tmp_path / f"plan.{fmt}"
    res = run_cli("export", str(EXAMPLES / "five_stops_local.json"), "-f", fmt, "-o", str(out))
    assert res.code == 2
    err = res.err
    assert extra in err and err.count("\n") == 1
    assert not out.exists()


def test_plan_with_a_missing_extra_writes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:

    hide_package(monkeypatch, "plotly")
    args = ["plan", str(EXAMPLES / "five_stops_local.json"), "--method", "greedy"]
    outs = ["-o", str(tmp_path / "p.json"), "--png", str(tmp_path / "p.png")]
    res = run_cli(*args, *outs, "--html", str(tmp_path / "p.html"))
    assert res.code == 2
    assert "uavplan[html]" in res.err
    assert list(tmp_path.iterdir()) == []
