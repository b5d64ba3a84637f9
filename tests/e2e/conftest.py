"""End-to-end fixtures: the whole platform started once for the package (every service on
its real models: the embedded LLM, models/vine, models/persona, models/motionlm), one
headless Chromium (Debian's, driven by Playwright; no browser download) and, per test, a
fresh browser context on the console with the key typed in.

Without a Chromium binary every test here is skipped, saying so; nothing passes unrun.
"""

from __future__ import annotations

import os
import secrets
import shutil
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from playwright.sync_api import Browser, expect, sync_playwright

from tests.e2e.console_page import VIEWPORT, ConsolePage, wait_ms
from tests.support.running_platform import RunningPlatform, alive, start_platform
from tests.support.timing import deadline_s

DEFAULT_CHROMIUM = "/usr/bin/chromium"


def chromium_binary() -> str | None:
    """`HRI_TEST_CHROMIUM`, else Debian's /usr/bin/chromium, else `chromium` on PATH."""
    named = os.environ.get("HRI_TEST_CHROMIUM")
    if named:
        return named if Path(named).exists() else None
    if Path(DEFAULT_CHROMIUM).exists():
        return DEFAULT_CHROMIUM
    return shutil.which("chromium")


@pytest.fixture(scope="package")
def chromium_path() -> str:
    path = chromium_binary()
    if path is None:
        pytest.skip(
            f"no Chromium binary ({DEFAULT_CHROMIUM} or HRI_TEST_CHROMIUM): "
            "`apt-get install chromium` runs the console's end-to-end tests"
        )
    return path


@pytest.fixture(scope="package")
def platform(
    chromium_path: str, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[RunningPlatform]:
    running = start_platform(tmp_path_factory.mktemp("platform"), f"e2e-{secrets.token_hex(12)}")
    pids = running.pids()
    yield running
    running.stop()
    left = [pid for pid in pids if alive(pid)]
    assert not left, f"platform processes still running after stop: {left}"


@pytest.fixture(scope="package")
def api(platform: RunningPlatform) -> Iterator[httpx.Client]:
    """The same gateway over plain HTTP, to compare what the console draws with the API."""
    with httpx.Client(
        base_url=platform.gateway_url,
        headers={"Authorization": f"Bearer {platform.key}"},
        timeout=deadline_s(120),
        trust_env=False,
    ) as client:
        yield client


@pytest.fixture(scope="package")
def browser(chromium_path: str) -> Iterator[Browser]:
    expect.set_options(timeout=wait_ms())
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=chromium_path, headless=True, args=["--disable-dev-shm-usage"]
        )
        yield browser
        browser.close()


@pytest.fixture
def console(browser: Browser, platform: RunningPlatform) -> Iterator[ConsolePage]:
    """A fresh context (no storage carried over) on /console/, the key accepted."""
    context = browser.new_context(viewport=VIEWPORT)  # type: ignore[arg-type]
    context.set_default_timeout(wait_ms())
    page = ConsolePage(context.new_page(), platform.gateway_url, platform.key)
    page.load()
    yield page
    context.close()
