"""The motion view in a real browser on the committed MoLaM bundle (models/motionlm): a
text-to-motion job started from the console is followed to its motion, which is loaded
frame for frame as the API stores it and played on the canvas."""

from __future__ import annotations

import httpx
import pytest
from playwright.sync_api import expect

from tests.e2e.console_page import HEX_ID, ConsolePage, wait_ms

pytestmark = pytest.mark.e2e
PROMPT = "two people shake hands"
SECONDS = 2


def test_a_generated_motion_is_loaded_and_played(console: ConsolePage, api: httpx.Client) -> None:
    console.open("motion")
    expect(console.by("motion-model")).to_contain_text("model ")
    console.by("motion-prompt").fill(PROMPT)
    console.by("motion-duration").fill(str(SECONDS))
    with console.page.expect_response(
        lambda r: r.url.endswith("/v1/motionlm/generations") and r.request.method == "POST",
        timeout=wait_ms(),
    ) as started:
        console.by("motion-generate").click()
    assert started.value.status == 202, started.value.text()
    job_id = started.value.json()["id"]

    # The job runs on the CPU: its own budget, then the page's usual wait.
    expect(console.by("motion-id")).to_have_value(HEX_ID, timeout=wait_ms(600))
    expect(console.by("motion-progress")).to_have_attribute("data-phase", "done")
    job = api.get(f"/v1/motionlm/generations/{job_id}").json()
    assert job["status"] == "done", job
    motion_id = console.by("motion-id").input_value()
    assert job["result"]["motion_ids"][0] == motion_id
    motion = api.get(f"/v1/motionlm/motions/{motion_id}").json()

    canvas = console.by("motion-canvas")
    expect(canvas).to_have_attribute("data-frames", str(motion["frames"]))
    expect(canvas).to_have_attribute("data-playing", "true")
    console.wait_attribute_at_least("motion-canvas", "data-frame", 5)  # it moves
    expect(console.by("motion-caption")).to_contain_text(f"{motion['persons']} people")

    console.by("motion-pause").click()
    expect(canvas).to_have_attribute("data-playing", "false")
    expect(console.by("motion-play")).to_be_enabled()
    console.shoot("motion")
    console.assert_clean()
