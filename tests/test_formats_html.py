"""The HTML page of a plan, loaded in a real headless browser (Debian's ``chromium``) with
the network cut off: no script errors, one marker per stop, the charts drawn. A screenshot is
kept next to the test's temporary files."""

from __future__ import annotations

import os
import re
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import uavplan
from tests.helpers import EXAMPLES, chromium_context, run_cli
from uavplan.formats.html import PLOT_DIV_ID, to_html
from uavplan.problem import Problem

COUNT_JS = """(kind) => {
  const groups = Array.from(document.querySelectorAll('#PLOT_DIV g.trace.scatter'));
  let n = 0;
  for (const g of groups) {
    const d = g.__data__;
    if (d && d[0] && d[0].trace && d[0].trace.meta === kind) {
      n += g.querySelectorAll('path.point').length;
    }
  }
  return n;
}""".replace("PLOT_DIV", PLOT_DIV_ID)


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    yield from chromium_context(tmp_path_factory.mktemp("chromium-profile"), 1450)


def _load(browser: Any, page_file: Path, shot: Path) -> tuple[Any, list[str], list[str]]:
    """Open the page offline; returns the page, script errors and blocked requests."""
    page = browser.new_page()
    errors: list[str] = []
    blocked: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.on(
        "console",
        lambda m: (
            errors.append(m.text)
            if m.type == "error"
            and "net::" not in m.text
            and "Failed to load resource" not in m.text
            else None
        ),
    )

    def route(r: Any) -> None:
        if r.request.url.startswith("file:"):
            r.continue_()
        else:
            blocked.append(r.request.url)
            r.abort()

    page.route("**/*", route)
    page.goto(page_file.as_uri())
    page.wait_for_function(
        f"document.querySelector('#{PLOT_DIV_ID} .main-svg') !== null", timeout=30000
    )
    page.screenshot(path=str(shot))
    return page, errors, blocked


def test_page_is_self_contained(campus: Problem) -> None:
    page = to_html(uavplan.solve(campus, "greedy"))
    assert not re.search(r"<script[^>]+src=", page), "the page must not fetch scripts"
    assert "cdn." not in page.split("<body>")[0]


@pytest.mark.parametrize("example", ["campus_deliveries.json", "five_stops_local.json"])
def test_page_in_headless_chromium(example: str, browser: Any, tmp_path: Path) -> None:
    problem = uavplan.load_problem(EXAMPLES / example)
    out = tmp_path / "plan.html"
    png = tmp_path / "plan.png"
    res = run_cli(
        "plan",
        str(EXAMPLES / example),
        "--method",
        "exact",
        "--html",
        str(out),
        "--png",
        str(png),
        "-o",
        str(tmp_path / "plan.json"),
    )
    assert res.code == 0
    plan = uavplan.solve(problem, "exact")
    shot = tmp_path / "screenshot.png"
    page, errors, blocked = _load(browser, out, shot)
    assert errors == []
    assert page.evaluate(COUNT_JS, "stop") == len(plan.stops)
    assert page.evaluate(COUNT_JS, "skipped") == len(plan.skipped)
    assert page.evaluate(COUNT_JS, "depot") == 1
    # the charts: mass and energy lines, one arrival and one deadline per stop
    assert page.evaluate(COUNT_JS, "arrival") == len(plan.stops)
    assert page.evaluate(COUNT_JS, "deadline") == len(plan.stops)
    lines = page.evaluate(
        f"Array.from(document.querySelectorAll('#{PLOT_DIV_ID} g.trace.scatter'))"
        ".filter(g => ['mass', 'energy', 'route'].includes(g.__data__[0].trace.meta))"
        ".map(g => g.querySelector('path.js-line').getAttribute('d').length)"
    )
    assert len(lines) == 3 and all(n > 10 for n in lines)
    labels = page.evaluate(
        f"Array.from(document.querySelectorAll('#{PLOT_DIV_ID} g.textpoint text'))"
        ".map(t => t.textContent).filter(t => t.endsWith(' m/s'))"
    )
    assert len(labels) == len(plan.legs)
    # WGS84: map tiles were asked for (and blocked); local frame: a plain metric canvas
    if problem.frame == "wgs84":
        assert blocked and all("tile.openstreetmap.org" in u for u in blocked)
    else:
        assert blocked == []
    assert shot.stat().st_size > 20000
    if os.environ.get("UAVPLAN_KEEP_SCREENSHOTS"):
        keep = Path(os.environ["UAVPLAN_KEEP_SCREENSHOTS"])
        keep.mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, keep / f"{Path(example).stem}.png")
        shutil.copy(png, keep / f"{Path(example).stem}-matplotlib.png")
    page.close()


def test_export_format_html_no_tiles(browser: Any, tmp_path: Path) -> None:
    out = tmp_path / "page.html"
    res = run_cli(
        "export",
        str(EXAMPLES / "campus_deliveries.json"),
        "-f",
        "html",
        "--no-tiles",
        "-o",
        str(out),
    )
    assert res.code == 0
    page, errors, blocked = _load(browser, out, tmp_path / "shot.png")
    assert errors == [] and blocked == []
    page.close()
