"""The operator console in one browser tab, as its contract names it (data-testids in
gateway/console/index.html): open a view, wait on an attribute, take a screenshot, and
every console error or uncaught exception the page raised on the way."""

from __future__ import annotations

import os
import re
import shutil
import struct
from dataclasses import dataclass, field
from pathlib import Path

from playwright.sync_api import ConsoleMessage, Error, Locator, Page, expect

from tests.support.processes import REPO_ROOT
from tests.support.timing import deadline_s

VIEWPORT = {"width": 1280, "height": 800}
ARTIFACTS = REPO_ROOT / ".artifacts" / "console"
DOCS_MEDIA = REPO_ROOT / "docs" / "media"
MAX_SCREENSHOT_BYTES = 400_000
HEX_ID = re.compile(r"^[0-9a-f]{32}$")  # session, plan and motion ids
WAIT_BASE_S = 120.0  # one wait for the page; a model's answer on a loaded machine included


def wait_ms(base_s: float = WAIT_BASE_S) -> float:
    return deadline_s(base_s) * 1000


def png_size(path: Path) -> tuple[int, int]:
    """Width and height from the PNG's IHDR chunk."""
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    width, height = struct.unpack(">II", head[16:24])
    return width, height


@dataclass
class ConsolePage:
    page: Page
    base_url: str
    key: str
    problems: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.page.on("console", self._on_console)
        self.page.on("pageerror", self._on_page_error)

    def _on_console(self, message: ConsoleMessage) -> None:
        if message.type == "error":
            self.problems.append(f"console error: {message.text} ({message.location})")

    def _on_page_error(self, error: Error) -> None:
        self.problems.append(f"uncaught: {error.message}\n{error.stack}")

    def by(self, testid: str) -> Locator:
        return self.page.get_by_test_id(testid)

    def load(self) -> None:
        """The console at /console/ with the key typed in and accepted."""
        self.page.goto(f"{self.base_url}/console/")
        self.by("key-input").fill(self.key)
        self.by("key-save").click()
        expect(self.by("key-status")).not_to_have_text("no key")

    def open(self, view: str) -> None:
        """The view's tab clicked: its section shown, every other one hidden."""
        self.by(f"tab-{view}").click()
        expect(self.page).to_have_url(f"{self.base_url}/console/#{view}")
        expect(self.by(f"view-{view}")).to_be_visible()
        for other in self.page.locator("section.view").all():
            if other.get_attribute("data-testid") != f"view-{view}":
                expect(other).to_be_hidden()

    def wait_attribute_at_least(
        self, testid: str, name: str, minimum: float, base_s: float = WAIT_BASE_S
    ) -> int:
        """Polls until the element's numeric attribute `name` reaches `minimum`."""
        self.page.wait_for_function(
            "([id, name, min]) => {"
            '  const el = document.querySelector(`[data-testid="${id}"]`);'
            "  return el !== null && Number(el.getAttribute(name)) >= min;"
            "}",
            arg=[testid, name, minimum],
            timeout=wait_ms(base_s),
        )
        return int(float(self.by(testid).get_attribute(name) or 0))

    def choose(self, testid: str, value: str) -> None:
        """Picks `value` in a select once the view has filled it from the API."""
        select = self.by(testid)
        expect(select.locator(f'option[value="{value}"]')).to_have_count(1)
        select.select_option(value)

    def shoot(self, view: str) -> Path:
        """The viewport as .artifacts/console/<view>.png (1280x800); copied to
        docs/media/console-<view>.png when HRI_CONSOLE_DOCS_MEDIA is set."""
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        path = ARTIFACTS / f"{view}.png"
        self.page.screenshot(path=str(path), type="png")
        assert png_size(path) == (VIEWPORT["width"], VIEWPORT["height"])
        assert path.stat().st_size < MAX_SCREENSHOT_BYTES, f"{path}: {path.stat().st_size} B"
        if os.environ.get("HRI_CONSOLE_DOCS_MEDIA"):
            DOCS_MEDIA.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, DOCS_MEDIA / f"console-{view}.png")
        return path

    def assert_clean(self) -> None:
        """No console error and no uncaught exception since the page was opened, and no
        error in the banner (the console catches its own failures and shows them there)."""
        assert not self.problems, "\n".join(self.problems)
        banner = self.by("error-banner")
        assert banner.is_hidden(), f"error banner: {banner.inner_text()}"
