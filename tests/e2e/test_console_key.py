"""Key handling in a real browser: after the console was used (every view opened, a live
simulator stream), the key is in this tab's sessionStorage and nowhere else the browser
keeps things (localStorage, cookies, page URLs); every REST call carried it as a bearer
header, the WebSocket as its `access_token` query. A key the gateway refuses says so."""

from __future__ import annotations

from urllib.parse import parse_qs, urlsplit

import pytest
from playwright.sync_api import Browser, Request, WebSocket, expect

from tests.e2e.console_page import VIEWPORT, ConsolePage
from tests.support.running_platform import RunningPlatform

pytestmark = pytest.mark.e2e
VIEWS = ("sim", "talk", "plan", "persona", "motion", "health")


def test_the_key_is_kept_in_the_tab_session_only(console: ConsolePage) -> None:
    requests: list[Request] = []
    sockets: list[WebSocket] = []
    console.page.on("request", requests.append)
    console.page.on("websocket", sockets.append)
    for view in VIEWS:
        console.open(view)
    console.open("sim")
    console.by("sim-start").click()
    console.wait_attribute_at_least("sim-frame", "data-frames", 1)
    console.by("sim-close").click()
    expect(console.by("sim-session-id")).to_have_text("none")
    expect(console.by("key-status")).to_have_text("key accepted")
    expect(console.by("key-input")).to_have_value("")

    key = console.key
    stored = console.page.evaluate(
        "() => ({local: Object.entries(localStorage), session: Object.entries(sessionStorage)})"
    )
    assert key in [value for _, value in stored["session"]]
    assert not any(key in name or key in value for name, value in stored["local"])
    cookies = console.page.context.cookies()
    assert not any(key in cookie["name"] or key in cookie["value"] for cookie in cookies)
    assert key not in console.page.url

    api_calls = [r for r in requests if urlsplit(r.url).path.startswith("/v1/")]
    assert api_calls, "the console made no API call"
    for request in requests:
        assert key not in request.url, request.url
    for request in api_calls:
        assert request.headers.get("authorization") == f"Bearer {key}", request.url
    assert sockets, "no WebSocket was opened"
    for socket in sockets:
        assert parse_qs(urlsplit(socket.url).query).get("access_token") == [key]
    console.assert_clean()


def test_a_new_tab_starts_without_the_key(browser: Browser, console: ConsolePage) -> None:
    other = browser.new_context(viewport=VIEWPORT)  # type: ignore[arg-type]
    try:
        page = other.new_page()
        page.goto(f"{console.base_url}/console/")
        expect(page.get_by_test_id("key-status")).to_have_text("no key")
        assert page.evaluate("() => sessionStorage.length + localStorage.length") == 0
    finally:
        other.close()


def test_a_refused_key_is_reported(browser: Browser, platform: RunningPlatform) -> None:
    context = browser.new_context(viewport=VIEWPORT)  # type: ignore[arg-type]
    try:
        page = ConsolePage(context.new_page(), platform.gateway_url, "not-the-key-0123")
        page.page.goto(f"{platform.gateway_url}/console/#health")
        page.by("key-input").fill(page.key)
        page.by("key-save").click()
        page.open("sim")  # its first call with the key is refused
        expect(page.by("key-status")).to_have_text("key refused (401)")
        banner = page.by("error-banner")
        expect(banner).to_be_visible()
        expect(banner).to_have_attribute("data-status", "401")
        # The one console message such a page shows is the browser's own for the 401.
        assert all("401" in problem for problem in page.problems), page.problems
    finally:
        context.close()
