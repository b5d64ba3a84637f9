"""The controller service as a real process behind the gateway, driving real simulator
sessions over their WebSocket stream with a policy trained in the session on recorded
demonstrations (tests/support/controller_checkpoints.py): executions and their events, stop
with a safe hold, a session that disappears mid-execution, bad input as problem+json, and
the policy served to an unmodified openpi client."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
import websockets.sync.client
from openpi_client.websocket_client_policy import WebsocketClientPolicy

from tests.conftest import TEST_KEY
from tests.support.timing import deadline_s

pytestmark = pytest.mark.integration
AUTH = {"Authorization": f"Bearer {TEST_KEY}"}
TASK = "plug_insertion"


def _session(gateway_url: str, seed: int = 7, config: str = "strip3-flap-next-left") -> str:
    body = {"task": TASK, "config": config, "seed": seed, "paced": False}
    response = httpx.post(
        f"{gateway_url}/v1/sim/sessions", headers=AUTH, json=body, timeout=deadline_s(60)
    )
    assert response.status_code == 201, response.text
    return str(response.json()["id"])


def _demo_plan(controller_checkpoints: tuple[Path, list]) -> list[str]:
    """The plan a demonstration followed (its scene graphs and edges) in its config."""
    episode = controller_checkpoints[1][0]
    assert episode["config"] == "strip3-flap-next-left"
    plan = [episode["keyframes"][0]["text"]]
    for k, subgoal in enumerate(episode["subgoals"]):
        plan += [subgoal["label"], episode["keyframes"][k + 1]["text"]]
    return plan


def _execute(gateway_url: str, **body: Any) -> httpx.Response:
    payload = {"task": TASK, "instruction": "plug the chargers into the power strip", **body}
    return httpx.post(
        f"{gateway_url}/v1/controller/executions",
        headers=AUTH,
        json=payload,
        timeout=deadline_s(60),
    )


def _wait(gateway_url: str, execution_id: str, timeout_s: float = 120) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        body = httpx.get(
            f"{gateway_url}/v1/controller/executions/{execution_id}", headers=AUTH
        ).json()
        if body["finished_at"] is not None:
            return dict(body)
        time.sleep(0.3)
    raise AssertionError(f"execution {execution_id} did not finish in {timeout_s} s")


def test_an_execution_streams_its_events_and_ends_reported_with_the_arm_held(
    gateway_url: str, controller_checkpoints: tuple[Path, list]
) -> None:
    session = _session(gateway_url)
    plan = _demo_plan(controller_checkpoints)
    response = _execute(gateway_url, session_id=session, plan=plan, options={"max_edge_ticks": 24})
    assert response.status_code == 202, response.text
    execution = response.json()
    assert execution["edges"] == plan[1::2] and execution["status"] == "running"
    # Through the gateway the path already carries its prefix (/v1/controller/...).
    assert execution["events_path"].startswith("/v1/controller/executions/")
    ws_url = gateway_url.replace("http", "ws", 1) + execution["events_path"]
    events = []
    with websockets.sync.client.connect(ws_url, additional_headers=AUTH) as ws:
        try:
            while True:
                events.append(json.loads(ws.recv(timeout=deadline_s(60))))
        except websockets.ConnectionClosedOK:
            pass
    kinds = [e["type"] for e in events]
    assert kinds[0] == "edge_started" and kinds[-1] == "finished" and "chunk" in kinds
    assert [e["seq"] for e in events] == list(range(len(events)))
    final = _wait(gateway_url, execution["id"])
    assert final["status"] in {"completed", "success", "failure", "stalled"}
    assert final["queries"] > 0 and final["ticks"] > 0 and final["query_ms_p99"] > 0
    state = httpx.get(f"{gateway_url}/v1/sim/sessions/{session}/state", headers=AUTH).json()
    assert state["tick"] >= final["ticks"]  # the hold is one more tick
    assert np.allclose(state["arm_target"], state["qpos"], atol=0.05)  # held where it stood


def _long_execution(
    gateway_url: str, controller_checkpoints: tuple, seed: int
) -> tuple[str, httpx.Response]:
    """An execution that runs for a long time: one action per query, and no edge may end
    before 4000 ticks (the episode's own 1200-tick timeout comes first), so however early
    the done head fires it is still running seconds later."""
    session = _session(gateway_url, seed=seed)
    response = _execute(
        gateway_url,
        session_id=session,
        plan=_demo_plan(controller_checkpoints),
        options={"max_edge_ticks": 4000, "min_edge_ticks": 4000, "execute_steps": 1},
    )
    assert response.status_code == 202, response.text
    return session, response


def test_stop_aborts_with_a_safe_hold(gateway_url: str, controller_checkpoints: tuple) -> None:
    session, response = _long_execution(gateway_url, controller_checkpoints, seed=8)
    execution_id = response.json()["id"]
    again = _execute(gateway_url, session_id=session, plan=_demo_plan(controller_checkpoints))
    assert again.status_code == 409 and execution_id in again.json()["detail"]
    time.sleep(1.0)
    stopped = httpx.post(
        f"{gateway_url}/v1/controller/executions/{execution_id}/stop",
        headers=AUTH,
        timeout=deadline_s(30),
    )
    assert stopped.status_code == 200, stopped.text
    assert _wait(gateway_url, execution_id)["status"] == "aborted"
    state = httpx.get(f"{gateway_url}/v1/sim/sessions/{session}/state", headers=AUTH).json()
    assert np.allclose(state["arm_target"], state["qpos"], atol=0.05)


def test_a_session_that_disappears_ends_the_execution_in_an_error(
    gateway_url: str, controller_checkpoints: tuple
) -> None:
    session, response = _long_execution(gateway_url, controller_checkpoints, seed=9)
    time.sleep(0.5)
    assert httpx.delete(f"{gateway_url}/v1/sim/sessions/{session}", headers=AUTH).status_code == 204
    final = _wait(gateway_url, response.json()["id"], timeout_s=60)
    assert final["status"] in {"error", "stalled"}, final
    assert final["reason"]


@pytest.mark.parametrize("policy", ["flat", "flat_blind"])
def test_the_flat_policies_run_without_a_plan(gateway_url: str, policy: str) -> None:
    session = _session(gateway_url, seed=10)
    response = _execute(
        gateway_url, session_id=session, policy=policy, options={"max_edge_ticks": 16}
    )
    assert response.status_code == 202, response.text
    final = _wait(gateway_url, response.json()["id"])
    assert final["status"] != "error", final
    assert final["policy"] == policy and final["edges"] == [""] and final["queries"] >= 2


@pytest.mark.parametrize(
    ("body", "status", "field"),
    [
        ({"policy": "flat", "plan": ["a", "b", "c"]}, 422, "body"),
        ({"policy": "flat_blind", "plan_id": "0" * 32}, 422, "body"),
        ({"plan": ["a", "b"]}, 422, "body"),
        ({"plan": ["n", "grasp(a)", "n"], "options": {"replan": True}}, 422, "body"),
        ({"plan": ["n", "x"] * 40 + ["n"]}, 422, "body.plan"),
        ({"plan": ["n", "grasp(teapot)", "n"]}, 422, "body.plan[1]"),
        ({"task": "no_such_task", "plan": ["n", "grasp(a)", "n"]}, 404, None),
        ({"plan_id": "0" * 32}, 404, None),
        ({"options": {"kappa_done": 1.5}, "plan": ["n", "e", "n"]}, 422, "body.options.kappa_done"),
        ({"options": {"min_edge_ticks": 500}, "plan": ["n", "e", "n"]}, 422, "body.options"),
    ],
)
def test_bad_executions_are_refused_with_the_field_at_fault(
    gateway_url: str, body: dict[str, Any], status: int, field: str | None
) -> None:
    session = _session(gateway_url, seed=11)
    response = _execute(gateway_url, session_id=session, **body)
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    if field is not None:
        fields = [e["field"] for e in response.json().get("errors", [])] or [
            response.json().get("field")
        ]
        assert any(str(f).startswith(field) for f in fields), response.json()


def test_an_unknown_session_or_execution_is_a_404(gateway_url: str) -> None:
    response = _execute(gateway_url, session_id="f" * 32, plan=["n", "grasp(a)", "n"])
    assert response.status_code == 404
    missing = httpx.get(f"{gateway_url}/v1/controller/executions/{'e' * 32}", headers=AUTH)
    assert missing.status_code == 404


def test_trained_policies_are_listed(gateway_url: str) -> None:
    body = httpx.get(f"{gateway_url}/v1/controller/policies", headers=AUTH).json()
    listed = {(p["task"], p["policy"]) for p in body["data"]}
    assert listed == {(TASK, "subgoal"), (TASK, "flat"), (TASK, "flat_blind")}
    assert all(p["horizon"] == 16 for p in body["data"])


def test_an_unmodified_openpi_client_queries_the_policy(
    controller_url: str, controller_checkpoints: tuple
) -> None:
    host = controller_url.removeprefix("http://")
    policy = WebsocketClientPolicy(host=host)
    metadata = policy.get_server_metadata()
    assert metadata["horizon"] == 16 and metadata["action_dim"] == 8
    # Every observation key comes with what it holds.
    assert set(metadata["observation_spec"]) == set(metadata["observation_keys"])
    assert metadata["observation_spec"]["observation/state"]["shape"] == [9]
    episode = controller_checkpoints[1][0]
    observation = {
        "observation/state": np.append(episode["qpos"][0], [0.0, 0.08]).astype(np.float32),
        "observation/objects": episode["object_poses"][0].reshape(-1),
        "prompt": episode["instruction"],
        "edge": episode["subgoals"][0]["label"],
        "node": episode["keyframes"][0]["text"],
        "next_node": episode["keyframes"][1]["text"],
    }
    result = policy.infer(observation)
    assert result["actions"].shape == (16, 8) and np.isfinite(result["actions"]).all()
    assert 0.0 <= result["p_done"] <= 1.0

    # a bad observation closes that client's socket with the reason; others go on
    other = WebsocketClientPolicy(host=host)
    with pytest.raises(RuntimeError, match="bad observation: observation/state"):
        other.infer({"observation/state": np.zeros(3), "prompt": "x"})
    assert policy.infer(observation)["actions"].shape == (16, 8)


def test_the_policy_stream_through_the_gateway_and_many_clients(gateway_url: str) -> None:
    url = gateway_url.replace("http", "ws", 1) + f"/v1/controller/policies/{TASK}/subgoal/stream"
    errors: list[BaseException] = []

    def client() -> None:
        try:
            policy = WebsocketClientPolicy(host=url, api_key=TEST_KEY)
            for _ in range(3):
                out = policy.infer({"qpos": np.zeros(7), "prompt": "plug the chargers"})
                assert out["actions"].shape == (16, 8)
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=client) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert not errors, errors
