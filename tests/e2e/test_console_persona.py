"""The persona view in a real browser on a built-in persona (models/persona): the console
streams its scripted people to a persona session and draws every decision that comes back
(the stage, the robot's face and motion, each person's cues)."""

from __future__ import annotations

import httpx
import pytest
from playwright.sync_api import expect

from tests.e2e.console_page import ConsolePage, wait_ms

pytestmark = pytest.mark.e2e
PERSONA = "captain-america"
FRAMES = 15  # 3 s of the scripted people at 5 frames/s


def test_a_persona_session_answers_the_scripted_people(
    console: ConsolePage, api: httpx.Client
) -> None:
    console.open("persona")
    console.choose("persona-select", PERSONA)
    expect(console.by("persona-drive-sim")).not_to_be_checked()
    with console.page.expect_response(
        lambda r: r.url.endswith("/v1/persona/sessions") and r.request.method == "POST",
        timeout=wait_ms(),
    ) as created:
        console.by("persona-start").click()
    assert created.value.status == 201, created.value.text()
    session_id = created.value.json()["id"]
    expect(console.by("persona-stop")).to_be_enabled()
    expect(console.by("persona-status")).to_contain_text(f"playing {PERSONA}")

    frames = console.wait_attribute_at_least("persona-stage", "data-frames", FRAMES)
    session = api.get(f"/v1/persona/sessions/{session_id}").json()
    assert session["persona"] == PERSONA
    assert session["frames"] >= frames  # every decision drawn answers a frame read
    expect(console.by("persona-face")).not_to_have_attribute("data-face", "")
    expect(console.by("persona-robot")).to_contain_text("attending")
    expect(console.by("persona-people").locator(".person").first).to_be_visible()
    console.shoot("persona")

    console.by("persona-stop").click()
    expect(console.by("persona-status")).to_have_text("stopped")
    expect(console.by("persona-start")).to_be_enabled()
    assert api.get(f"/v1/persona/sessions/{session_id}").status_code == 404
    console.assert_clean()
