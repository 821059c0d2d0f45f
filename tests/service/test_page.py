"""The operator's page in headless Chromium with the network cut off (only the service on
127.0.0.1 answers): no script errors, one row per request, one marker per planned stop, and
an application's token shows only its own requests."""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.helpers import chromium_context
from tests.service.conftest import TOKENS, Server, auth, start_server, write_config
from uavplan.service.page import PAGE_HTML


def test_page_fetches_nothing_from_the_network() -> None:
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=", PAGE_HTML)
    assert "http://" not in PAGE_HTML.replace("http://www.w3.org/2000/svg", "")
    assert "https://" not in PAGE_HTML


@pytest.fixture(scope="module")
def planned(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    folder = tmp_path_factory.mktemp("page")
    srv = start_server(write_config(folder, TOKENS, quiet_s=0.2))
    with httpx.Client(base_url=srv.url, timeout=10) as c:
        for i, app in enumerate(["app01", "app01", "app02"]):
            body = {
                "lat": 52.2 + 0.002 * i,
                "lon": 0.12 + 0.003 * i,
                "payload_kg": 0.1,
                "deadline_in_s": 900,
                "ref": f"parcel-{i}",
            }
            assert c.post("/v1/requests", json=body, headers=auth(app)).status_code == 201
        for _ in range(100):
            rows = c.get("/v1/requests", headers=auth("operator")).json()["requests"]
            if all(r["status"] == "planned" for r in rows):
                break
            time.sleep(0.1)
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    yield from chromium_context(tmp_path_factory.mktemp("chromium-profile"), 1400)


def _open(browser: Any, server: Server, who: str) -> tuple[Any, list[str], list[str]]:
    page = browser.new_page()
    errors: list[str] = []
    blocked: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)

    def route(r: Any) -> None:
        if r.request.url.startswith(server.url):
            r.continue_()
        else:
            blocked.append(r.request.url)
            r.abort()

    page.route("**/*", route)
    page.goto(f"{server.url}/#token={TOKENS[who]}")
    page.wait_for_function("document.querySelectorAll('tr.request').length > 0", timeout=15000)
    return page, errors, blocked


def test_operator_sees_every_request_and_the_planned_sortie(
    browser: Any, planned: Server, tmp_path_factory: pytest.TempPathFactory
) -> None:
    tmp_path: Path = tmp_path_factory.getbasetemp()
    page, errors, blocked = _open(browser, planned, "operator")
    page.wait_for_function("document.querySelectorAll('#map circle.stop').length === 3")
    page.screenshot(path=str(tmp_path / "operator.png"))
    assert page.locator("tr.request").count() == 3
    assert page.locator("#map circle.stop").count() == 3
    assert page.locator("#map polyline.route").count() == 1
    assert page.locator("#map rect.depot").count() == 1
    assert page.locator("#mission").inner_text() == "planned"
    assert page.locator("#dispatch").is_visible()
    statuses = page.locator("tr.request td:nth-child(2)").all_inner_texts()
    assert statuses == ["planned"] * 3
    assert "token" not in page.url
    assert errors == [] and blocked == []
    page.close()


def test_application_sees_only_its_own(browser: Any, planned: Server) -> None:
    page, errors, blocked = _open(browser, planned, "app02")
    page.wait_for_timeout(300)
    assert page.locator("tr.request").count() == 1
    assert page.locator("#map circle.stop").count() == 1
    assert not page.locator("#dispatch").is_visible()
    assert page.locator("tr.request td").first.inner_text() == "parcel-2"
    assert errors == [] and blocked == []
    page.close()


def test_page_follows_changes_live(browser: Any, planned: Server) -> None:
    page, errors, _ = _open(browser, planned, "app01")
    with httpx.Client(base_url=planned.url, timeout=10) as c:
        rows = c.get("/v1/requests", headers=auth("app01")).json()["requests"]
        rid = rows[0]["id"]
        assert c.delete(f"/v1/requests/{rid}", headers=auth("app01")).status_code == 200
    page.wait_for_function(
        f"""(() => {{
            const tr = document.querySelector('tr.request[data-id="{rid}"]');
            return tr !== null && tr.children[1].textContent === 'cancelled';
        }})()""",
        timeout=5000,
    )
    assert errors == []
    page.close()
