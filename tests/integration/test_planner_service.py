"""The planner service as a real process behind the gateway, on checkpoints trained in the
session (tests/conftest.py): plans with their trees, the SVG drawing, the trained planners,
a plan from a live simulator session, and bad input answered with problem+json."""

import httpx
import pytest

from tests.conftest import TEST_KEY
from tests.support.timing import deadline_s
from tests.unit.planner import synthetic

pytestmark = pytest.mark.integration
AUTH = {"Authorization": f"Bearer {TEST_KEY}"}


def _plan(gateway_url: str, **body: object) -> httpx.Response:
    payload = {"instruction": synthetic.INSTRUCTION, "task": "blocks", **body}
    if "scene_graph" not in body and "session_id" not in body:
        payload["scene_graph"] = synthetic.START
    return httpx.post(
        f"{gateway_url}/v1/planner/plans", headers=AUTH, json=payload, timeout=deadline_s(60)
    )


def test_full_plans_the_branch_that_succeeded_and_keeps_its_tree(gateway_url: str) -> None:
    response = _plan(gateway_url, search={"beam": 2, "proposals": 2, "iterations": 4})
    assert response.status_code == 200, response.text
    plan = response.json()
    assert plan["variant"] == "full" and plan["plan"][0] == synthetic.START
    assert plan["edges"] and plan["edges"][0] == "grasp(red block)"
    assert len(plan["plan"]) == 2 * len(plan["edges"]) + 1
    tree = plan["tree"]
    assert tree["nodes"][0]["id"] == 0 and 1 <= tree["iterations"] <= 4
    assert {e["parent"] for e in tree["edges"]} <= {n["id"] for n in tree["nodes"]}
    assert all(0.0 <= n["value"] <= 1.0 for n in tree["nodes"])
    saved = httpx.get(f"{gateway_url}/v1/planner/plans/{plan['id']}", headers=AUTH)
    assert saved.status_code == 200 and saved.json()["edges"] == plan["edges"]
    svg = httpx.get(f"{gateway_url}/v1/planner/plans/{plan['id']}/tree.svg", headers=AUTH)
    assert svg.status_code == 200 and svg.headers["content-type"].startswith("image/svg+xml")
    assert svg.text.startswith("<svg") and "grasp(red block)" in svg.text


def test_chain_is_greedy(gateway_url: str) -> None:
    plan = _plan(gateway_url, variant="chain", search={"beam": 3, "proposals": 3}).json()
    assert (plan["search"]["beam"], plan["search"]["proposals"]) == (1, 1)
    assert all(len(n["scene"]) > 0 for n in plan["tree"]["nodes"])
    assert plan["search"]["effects"] == "repair"  # the default
    assert all(isinstance(n["corrected"], list) for n in plan["tree"]["nodes"])


def test_the_effects_policy_is_a_request_field(gateway_url: str) -> None:
    failing = _plan(gateway_url, search={"effects": "fail"}).json()
    assert failing["search"]["effects"] == "fail"
    chosen = _plan(gateway_url, search={"effects": "off"}).json()
    assert chosen["search"]["effects"] == "off"
    assert all(n["effects_missed"] == [] for n in chosen["tree"]["nodes"])


def test_the_plan_selection_is_a_request_field(gateway_url: str) -> None:
    default = _plan(gateway_url).json()
    assert default["search"]["selection"] == "q"  # Algorithm 1, line 8
    weakest = _plan(gateway_url, search={"selection": "weakest"}).json()
    assert weakest["search"]["selection"] == "weakest"
    assert set(weakest["edges"]) <= {e["text"] for e in weakest["tree"]["edges"]}


def test_trained_planners_are_listed(gateway_url: str) -> None:
    body = httpx.get(f"{gateway_url}/v1/planner/planners", headers=AUTH).json()
    assert {(p["task"], p["variant"]) for p in body["data"]} == {
        ("blocks", "chain"),
        ("blocks", "full"),
    }
    assert body["count"] == 2 and all(p["parameters"] for p in body["data"])
    assert {p["backbone"] for p in body["data"]} == {"tiny"}


def test_a_plan_from_a_live_simulator_session(gateway_url: str) -> None:
    session = httpx.post(
        f"{gateway_url}/v1/sim/sessions", headers=AUTH, json={"task": "plug_insertion"}
    ).json()
    try:
        response = _plan(gateway_url, session_id=session["id"], search={"iterations": 2})
        assert response.status_code == 200, response.text
        graph = httpx.get(
            f"{gateway_url}/v1/sim/sessions/{session['id']}/scene-graph",
            headers=AUTH,
            params={"boxes": "projection"},
        ).json()
        assert response.json()["plan"][0] == graph["text"]  # the root is the session's scene
    finally:
        httpx.delete(f"{gateway_url}/v1/sim/sessions/{session['id']}", headers=AUTH)


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"instruction": ""}, "body.instruction"),
        ({"search": {"beam": 0}}, "body.search.beam"),
        ({"search": {"alpha": 1.5}}, "body.search.alpha"),
        ({"search": {"effects": "hope"}}, "body.search.effects"),
        ({"search": {"selection": "best"}}, "body.search.selection"),
        ({"variant": "forest"}, "body.variant"),
        ({"scene_graph": synthetic.START, "session_id": "0" * 32}, "body"),
        ({"session_id": "not-hex"}, "body.session_id"),
        ({"scene_graph": "the table is red"}, "body.scene_graph"),  # not a scene graph
    ],
)
def test_bad_input_names_the_field(gateway_url: str, body: dict, field: str) -> None:
    response = _plan(gateway_url, **body)
    assert response.status_code == 422, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    assert response.json()["errors"][0]["field"] == field


def test_unknown_planner_session_and_plan_are_404(gateway_url: str) -> None:
    unknown = _plan(gateway_url, task="juggling")
    assert unknown.status_code == 404 and "available: blocks/chain, blocks/full" in unknown.text
    gone = _plan(gateway_url, session_id="0" * 32)
    assert gone.status_code == 404 and "simulator session" in gone.text
    missing = httpx.get(f"{gateway_url}/v1/planner/plans/{'0' * 32}", headers=AUTH)
    assert missing.status_code == 404


def test_a_scene_graph_longer_than_the_context_is_422(gateway_url: str) -> None:
    long_scene = "\n".join(f"block {i} at ({i}, {i}) box [{i} {i} {i} {i}]" for i in range(300))
    response = _plan(gateway_url, scene_graph=long_scene[:8000])
    assert response.status_code == 422, response.text
    assert response.json()["errors"][0]["field"] == "body.scene_graph"
