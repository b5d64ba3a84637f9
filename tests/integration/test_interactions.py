"""`POST /v1/interactions` on the real services: the command goes to CLARA in a fresh
simulator session; what happens next follows CLARA's decision, and every outcome is
reported (here the test planners know no plug-insertion task, so a clear command fails at
the planner step with its problem detail)."""

from __future__ import annotations

import httpx
import pytest

from tests.conftest import TEST_KEY
from tests.support.timing import deadline_s

pytestmark = pytest.mark.integration
AUTH = {"Authorization": f"Bearer {TEST_KEY}"}


def test_a_command_is_decided_by_clara_and_reported(gateway_url: str) -> None:
    body = {"command": "plug the chargers into the power strip", "samples": 2, "seed": 3}
    response = httpx.post(
        f"{gateway_url}/v1/interactions", headers=AUTH, json=body, timeout=deadline_s(300)
    )
    assert response.status_code == 200, response.text
    out = response.json()
    assert out["decision"]["label"] in {"clear", "ambiguous", "infeasible"}
    assert len(out["session_id"]) == 32 and "clara" in out["timing_ms"]
    if out["decision"]["label"] == "clear":
        assert out["status"] == "failed" and "planner" in out["error"]
    else:
        assert out["status"] in {"needs_clarification", "refused"} and out["execution"] is None
    again = httpx.get(f"{gateway_url}/v1/interactions/{out['id']}", headers=AUTH)
    assert again.status_code == 200 and again.json() == out
    session = httpx.get(f"{gateway_url}/v1/sim/sessions/{out['session_id']}", headers=AUTH)
    assert session.status_code == 200


def test_interactions_need_a_key_and_valid_input(gateway_url: str) -> None:
    url = f"{gateway_url}/v1/interactions"
    assert httpx.post(url, json={"command": "x"}).status_code == 401
    bad = httpx.post(url, headers=AUTH, json={"command": ""})
    assert bad.status_code == 422 and bad.json()["errors"][0]["field"] == "body.command"
    # A keyless caller is refused before the body is read: it learns nothing of the schema.
    keyless = httpx.post(url, json={"command": ""})
    assert keyless.status_code == 401 and "errors" not in keyless.json()
    # A task the simulator does not know is the caller's input at fault, named.
    unknown = httpx.post(url, headers=AUTH, json={"command": "go", "task": "no_such_task"})
    assert unknown.status_code == 422, unknown.text
    assert unknown.json()["errors"][0]["field"] == "body.task"
    assert "known tasks" in unknown.json()["errors"][0]["message"]
    wrong_method = httpx.put(url, headers=AUTH, json={})
    assert wrong_method.status_code == 405 and wrong_method.headers["allow"] == "POST"
    one = httpx.delete(f"{url}/{'0' * 32}", headers=AUTH)
    assert one.status_code == 405 and one.headers["allow"] == "GET, HEAD"


def test_interactions_declare_their_key_in_the_contract(gateway_url: str) -> None:
    document = httpx.get(f"{gateway_url}/openapi.json").json()
    post = document["paths"]["/v1/interactions"]["post"]
    assert post["security"] and "401" in post["responses"]


def test_an_unknown_interaction_is_404(gateway_url: str) -> None:
    url = f"{gateway_url}/v1/interactions/{'0' * 32}"
    assert httpx.get(url, headers=AUTH).status_code == 404
