"""The talk view in a real browser on CLARA and the embedded LLM: a command typed in comes
back as the decision CLARA made (the label, sigma and every sample, as the API answered),
and an ambiguous one opens the dialogue that an answer typed in moves on."""

from __future__ import annotations

import re
from collections.abc import Iterator

import httpx
import pytest
from playwright.sync_api import expect

from tests.e2e.console_page import ConsolePage, wait_ms

pytestmark = pytest.mark.e2e
SAMPLES = 4  # CLARA's samples per command: few, on a shared machine
DIALOGUE_ROBOT = "console-dialogue"
# Commands vague enough that samples disagree: with threshold 0 each one that the robot
# can do is ambiguous; the first the small model calls feasible is taken.
VAGUE = (
    "put the block in the bowl",
    "pick a block",
    "move something somewhere",
    "put it there",
    "give me a block",
)
ANSWER = "the red block, into the green bowl"


@pytest.fixture
def dialogue_robot(api: httpx.Client) -> Iterator[str]:
    """The tabletop profile with threshold 0: any disagreement between samples is doubt."""
    tabletop = api.get("/v1/clara/robots/tabletop").json()
    profile = {k: tabletop[k] for k in ("type", "description", "actions", "demonstrations")}
    api.delete(f"/v1/clara/robots/{DIALOGUE_ROBOT}")  # left by an interrupted run
    made = api.post("/v1/clara/robots", json={**profile, "name": DIALOGUE_ROBOT, "threshold": 0})
    assert made.status_code == 201, made.text
    yield DIALOGUE_ROBOT
    api.delete(f"/v1/clara/robots/{DIALOGUE_ROBOT}")


def _send(console: ConsolePage, command: str) -> dict:
    """Types the command, sends it and returns CLARA's answer as the page received it."""
    console.by("talk-command").fill(command)
    with console.page.expect_response(
        lambda r: r.url.endswith("/v1/clara/classify") and r.request.method == "POST",
        timeout=wait_ms(),
    ) as answered:
        console.by("talk-send").click()
    response = answered.value
    assert response.status == 200, response.text()
    decision: dict = response.json()
    expect(console.by("talk-decision")).to_have_attribute("data-decision", decision["label"])
    return decision


def _open_talk(console: ConsolePage, task: str, robot: str) -> None:
    console.open("talk")
    console.choose("talk-task", task)
    console.choose("talk-robot", robot)
    console.by("talk-samples-n").fill(str(SAMPLES))


def test_a_command_comes_back_as_clara_decided(console: ConsolePage) -> None:
    _open_talk(console, "plug_insertion", "plug_insertion")
    decision = _send(console, "plug the chargers into the power strip")
    assert decision["label"] in ("clear", "ambiguous"), decision
    expect(console.by("talk-decision")).to_have_text(decision["label"])
    expect(console.by("talk-samples").locator("li")).to_have_count(SAMPLES)
    expect(console.by("talk-sigma")).to_have_attribute("data-sigma", re.compile(r"^[0-9.e-]+$"))
    sigma = float(console.by("talk-sigma").get_attribute("data-sigma") or "nan")
    assert sigma == pytest.approx(decision["sigma"])
    expect(console.by("talk-objects")).to_contain_text("scene: ")
    if decision["label"] == "clear":
        expect(console.by("talk-execute")).to_be_enabled()
        expect(console.by("talk-question")).to_contain_text("plan: ")
    else:
        expect(console.by("talk-answer")).to_be_enabled()
    console.assert_clean()


def test_an_answer_moves_the_dialogue_on(
    dialogue_robot: str, console: ConsolePage, api: httpx.Client
) -> None:
    _open_talk(console, "tabletop", dialogue_robot)
    decision = None
    for command in VAGUE:
        decision = _send(console, command)
        if decision["label"] == "ambiguous":
            break
    assert decision is not None and decision["label"] == "ambiguous", decision
    expect(console.by("talk-question")).to_have_text(decision["question"])
    expect(console.by("talk-dialogue").locator("li")).to_have_count(2)  # command, question
    # A grounded question's options are buttons; the model's own question has none.
    expect(console.by("talk-options").locator("button")).to_have_count(len(decision["options"]))

    answer = console.by("talk-answer")
    expect(answer).to_be_enabled()
    answer.fill(ANSWER)
    with console.page.expect_response(
        lambda r: "/v1/clara/sessions/" in r.url and r.url.endswith("/answer"), timeout=wait_ms()
    ) as answered:
        console.by("talk-answer-send").click()
    assert answered.value.status == 200, answered.value.text()
    record = answered.value.json()
    expect(console.by("talk-decision")).to_have_attribute("data-decision", record["last"]["label"])
    expect(console.by("talk-dialogue")).to_contain_text(f"you: {ANSWER}")
    session = api.get(f"/v1/clara/sessions/{decision['session_id']}").json()
    assert session["turns"][0]["answer"] == ANSWER
    console.shoot("talk")
    console.assert_clean()
