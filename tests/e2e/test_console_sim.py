"""The simulator view in a real browser: a session started from the console streams live
camera frames over its WebSocket and shows the scene graph the simulator reports."""

from __future__ import annotations

import httpx
import pytest
from playwright.sync_api import expect

from tests.e2e.console_page import HEX_ID, ConsolePage

pytestmark = pytest.mark.e2e


def test_a_session_streams_live_frames_and_its_scene_graph(
    console: ConsolePage, api: httpx.Client
) -> None:
    console.open("sim")
    console.choose("sim-task", "plug_insertion")
    console.by("sim-start").click()
    session_id = console.by("sim-session-id")
    expect(session_id).to_have_text(HEX_ID)
    session = api.get(f"/v1/sim/sessions/{session_id.inner_text()}")
    assert session.status_code == 200, session.text

    frames = console.wait_attribute_at_least("sim-frame", "data-frames", 2)
    assert frames >= 2
    frame = console.by("sim-frame")
    assert (frame.get_attribute("src") or "").startswith("data:image/jpeg;base64,")
    assert frame.evaluate("img => img.complete && img.naturalWidth > 0")
    expect(console.by("sim-instruction")).to_have_text(session.json()["config"]["instruction"])
    expect(console.by("sim-status")).to_contain_text("tick")

    graph = api.get(
        f"/v1/sim/sessions/{session_id.inner_text()}/scene-graph", params={"boxes": "projection"}
    )
    assert graph.status_code == 200, graph.text
    nodes = len(graph.json()["nodes"])
    expect(console.by("sim-scene-graph")).to_have_attribute("data-nodes", str(nodes))
    expect(console.by("sim-scene-graph").locator("ul.nodes > li")).to_have_count(nodes)
    console.shoot("sim")

    closed = session_id.inner_text()
    console.by("sim-close").click()
    expect(session_id).to_have_text("none")
    expect(console.by("sim-status")).to_have_text("closed")
    assert api.get(f"/v1/sim/sessions/{closed}").status_code == 404
    console.assert_clean()
