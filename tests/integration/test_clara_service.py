"""CLARA as a real process on the real embedded LLM, through the gateway: decisions, the
clarifying dialogue, robot profiles and calibration in Redis, bad input, a dead LLM."""

import time
from pathlib import Path

import httpx
import pytest

from tests.conftest import TEST_KEY
from tests.support.processes import free_port, start_app
from tests.support.timing import deadline_s

pytestmark = [pytest.mark.integration, pytest.mark.slow]
AUTH = {"Authorization": f"Bearer {TEST_KEY}"}
SCENE = {"objects": ["red block", "blue block", "yellow block", "green bowl", "blue bowl"]}


def _classify(gateway_url: str, **body: object) -> httpx.Response:
    return httpx.post(
        f"{gateway_url}/v1/clara/classify",
        headers=AUTH,
        timeout=deadline_s(300),
        json={"scene": SCENE, "robot": "tabletop", "seed": 1, **body},
    )


def test_a_decision_reports_every_sample_and_its_timing(gateway_url: str) -> None:
    response = _classify(gateway_url, goal="put the red block in the green bowl", samples=6)
    assert response.status_code == 200, response.text
    body = response.json()
    assert body["label"] in ("clear", "ambiguous", "infeasible")
    assert len(body["samples"]) == 6 and body["sigma"] >= 0
    assert body["unparseable"] == sum(1 for s in body["samples"] if s["parse_error"])
    assert {"sampling", "sigma", "total"} <= set(body["timing_ms"])
    if body["label"] == "clear":
        assert body["plan"][-1] == "robot.done()"


def _custom_robot(gateway_url: str, name: str, threshold: float | None = None) -> dict:
    tabletop = httpx.get(f"{gateway_url}/v1/clara/robots/tabletop", headers=AUTH).json()
    profile = {k: tabletop[k] for k in ("type", "description", "actions", "demonstrations")}
    profile.update(name=name, threshold=threshold)
    httpx.delete(f"{gateway_url}/v1/clara/robots/{name}", headers=AUTH)  # left by a killed run
    response = httpx.post(f"{gateway_url}/v1/clara/robots", headers=AUTH, json=profile)
    assert response.status_code == 201, response.text
    return response.json()


def test_custom_robots_live_in_redis(gateway_url: str) -> None:
    robots = httpx.get(f"{gateway_url}/v1/clara/robots", headers=AUTH).json()
    assert {"cooking", "cleaning", "massaging", "tabletop"} <= {r["name"] for r in robots["data"]}
    created = _custom_robot(gateway_url, "arm-crud")
    assert created["builtin"] is False
    again = httpx.post(
        f"{gateway_url}/v1/clara/robots",
        headers=AUTH,
        json={
            **{k: created[k] for k in ("name", "type", "description", "actions", "demonstrations")}
        },
    )
    assert again.status_code == 409
    assert httpx.delete(f"{gateway_url}/v1/clara/robots/arm-crud", headers=AUTH).status_code == 204
    missing = httpx.get(f"{gateway_url}/v1/clara/robots/arm-crud", headers=AUTH)
    assert missing.status_code == 404 and "known robots" in missing.json()["detail"]
    assert httpx.delete(f"{gateway_url}/v1/clara/robots/cooking", headers=AUTH).status_code == 409


def test_calibration_sets_the_percentile_threshold(gateway_url: str) -> None:
    _custom_robot(gateway_url, "arm-calibrate")
    examples = [
        {"goal": g, "scene": SCENE}
        for g in (
            "put the red block in the green bowl",
            "put the blue block in the blue bowl",
            "put the yellow block in the green bowl",
        )
    ]
    base = f"{gateway_url}/v1/clara/robots/arm-calibrate/calibrate"
    response = httpx.post(
        base, headers=AUTH, json={"examples": examples, "percentile": 50, "samples": 4}
    )
    assert response.status_code == 202, response.text
    job = response.json()
    assert job["status"] in ("queued", "running") and job["total"] == 3
    deadline = time.monotonic() + deadline_s(300)
    while job["status"] in ("queued", "running") and time.monotonic() < deadline:
        time.sleep(0.5)
        job = httpx.get(f"{base}/{job['id']}", headers=AUTH).json()
    assert job["status"] == "done", job
    body = job["result"]
    assert len(body["sigmas"]) == 3
    assert body["threshold"] == pytest.approx(sorted(body["sigmas"])[1])
    robot = httpx.get(f"{gateway_url}/v1/clara/robots/arm-calibrate", headers=AUTH).json()
    assert robot["threshold"] == pytest.approx(body["threshold"])
    assert robot["calibration"]["percentile"] == 50
    assert httpx.get(f"{base}/{'0' * 32}", headers=AUTH).status_code == 404
    assert httpx.get(f"{base}/{'0' * 32}", headers=AUTH).status_code == 404
    httpx.delete(f"{gateway_url}/v1/clara/robots/arm-calibrate", headers=AUTH)


def test_an_ambiguous_command_opens_a_dialogue_that_the_answer_moves_on(gateway_url: str) -> None:
    # Threshold 0: any disagreement between samples makes the command uncertain, so the
    # dialogue machinery runs whatever the small model's preferences.
    _custom_robot(gateway_url, "arm-dialogue", threshold=0.0)
    body = None
    for goal in (
        "put the block in the bowl",
        "pick a block",
        "move something somewhere",
        "put it there",
        "give me a block",
    ):
        candidate = _classify(
            gateway_url, goal=goal, robot="arm-dialogue", samples=6, grounding=False
        ).json()
        if candidate["label"] == "ambiguous":
            body = candidate
            break
    assert body is not None, "no ambiguous decision among the candidate commands"
    question = body["question"]
    assert (question.startswith("Please") or question.endswith("?")) and body["session_id"]
    base = f"{gateway_url}/v1/clara/sessions/{body['session_id']}"
    session = httpx.get(base, headers=AUTH).json()
    assert session["status"] == "open" and session["turns"][0]["answer"] is None
    after = httpx.post(
        f"{base}/answer",
        headers=AUTH,
        timeout=deadline_s(300),
        json={"answer": "the red block, into the green bowl"},
    ).json()
    assert after["turns"][0]["answer"] == "the red block, into the green bowl"
    assert after["status"] in ("open", "clear", "infeasible", "gave_up")
    if after["status"] != "open":
        again = httpx.post(f"{base}/answer", headers=AUTH, json={"answer": "yes"})
        assert again.status_code == 409
    httpx.delete(f"{gateway_url}/v1/clara/robots/arm-dialogue", headers=AUTH)


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"goal": ""}, "body.goal"),
        ({"goal": "x" * 501}, "body.goal"),
        ({"goal": "pick", "scene": {"objects": []}}, "body.scene.objects"),
        ({"goal": "pick", "scene": {"objects": ["cup", "cup"]}}, "body.scene.objects"),
        ({"goal": "pick", "samples": 0}, "body.samples"),
        (
            {"goal": "pick", "scene": {"objects": [f"{i:02d}" + "x" * 70 for i in range(30)]}},
            "body.scene",
        ),
    ],
)
def test_bad_input_names_the_field(gateway_url: str, body: dict, field: str) -> None:
    response = _classify(gateway_url, **body)
    assert response.status_code == 422
    assert response.json()["errors"][0]["field"] == field


def test_unknown_robot_is_404(gateway_url: str) -> None:
    response = _classify(gateway_url, goal="pick a block", robot="nobody")
    assert response.status_code == 404 and "known robots" in response.json()["detail"]


def test_an_unreachable_llm_is_a_clear_503(log_dir: Path, redis_url: str) -> None:
    process, url = start_app(
        "clara-no-llm",
        "services.clara.app:create_app",
        log_dir,
        {"REDIS_URL": redis_url, "LLM_BASE_URL": f"http://127.0.0.1:{free_port()}/v1"},
    )
    try:
        response = httpx.post(
            f"{url}/classify",
            timeout=deadline_s(30),
            json={"goal": "pick a block", "scene": SCENE, "robot": "tabletop"},
        )
        ready = httpx.get(f"{url}/readyz").json()
    finally:
        process.stop()
    assert response.status_code == 503
    assert "LLM" in response.json()["detail"] and response.headers["retry-after"]
    assert {c["name"]: c["ok"] for c in ready["checks"]}["llm"] is False


def test_an_answer_naming_an_offered_option_is_read_off_the_samples(clara_url: str) -> None:
    # Threshold 0 makes any split between samples a question, so the grounded question and
    # its options appear whatever the small model prefers.
    tabletop = httpx.get(f"{clara_url}/robots/tabletop").json()
    profile = {k: tabletop[k] for k in ("type", "description", "actions", "demonstrations")}
    httpx.delete(f"{clara_url}/robots/arm-options")  # left by a killed run
    created = httpx.post(
        f"{clara_url}/robots", json={**profile, "name": "arm-options", "threshold": 0.0}
    )
    assert created.status_code == 201, created.text
    body = None
    for goal in ("pick a block", "put a block in a bowl", "give me a block", "move a block"):
        candidate = httpx.post(
            f"{clara_url}/classify",
            timeout=deadline_s(300),
            json={"goal": goal, "scene": SCENE, "robot": "arm-options", "samples": 8, "seed": 3},
        ).json()
        assert "label" in candidate, candidate
        if candidate["label"] == "ambiguous" and candidate["options"]:
            body = candidate
            break
    assert body is not None, "no grounded question among the candidate commands"
    assert set(body["options"]) <= set(SCENE["objects"]) and len(body["options"]) >= 2
    option = body["options"][-1]  # the least sampled: the samples' majority is not enough
    after = httpx.post(
        f"{clara_url}/sessions/{body['session_id']}/answer",
        timeout=deadline_s(300),
        json={"answer": f"the {option}, please"},
    ).json()
    last = after["last"]
    assert last["answered_option"] == option
    # The decision's samples are the earlier grounded ones that chose the option.
    earlier = [s["text"] for s in body["samples"] if s["grounded"]]
    assert last["samples"] and all(s["text"] in earlier for s in last["samples"])
    assert all(option in s["text"].lower() for s in last["samples"])
    if after["status"] == "clear":
        assert any(f"({option})" in step for step in last["plan"])
    else:  # the samples that chose it still split: the next question is about that
        assert after["status"] == "open" and last["options"] and option not in last["options"]
    httpx.delete(f"{clara_url}/robots/arm-options")
