"""The plan view in a real browser on the committed plug insertion planner (models/vine): a
plan made from the console is drawn with as many nodes as the plan's tree in the API has,
its chosen path marked, and a node's details shown on a click."""

from __future__ import annotations

import re
from itertools import pairwise

import httpx
import pytest
from playwright.sync_api import expect

from tests.e2e.console_page import HEX_ID, ConsolePage, wait_ms

pytestmark = pytest.mark.e2e


def _chosen_path(tree: dict) -> list[int]:
    """Node ids from the root to the leaf ranked first, read from the plan's JSON."""
    nodes = {node["id"]: node for node in tree["nodes"]}
    node = next(node for node in tree["nodes"] if node["rank"] == 0)
    path = [node["id"]]
    while node["parent"] is not None:
        node = nodes[node["parent"]]
        path.insert(0, node["id"])
    return path


def _make_plan(console: ConsolePage, api: httpx.Client) -> dict:
    """A full plug insertion plan made from the console, as the API stores it."""
    console.open("plan")
    console.choose("plan-task", "plug_insertion")
    console.by("plan-variant").select_option("full")
    console.by("plan-start").click()
    expect(console.by("plan-id")).to_have_value(HEX_ID)
    response = api.get(f"/v1/planner/plans/{console.by('plan-id').input_value()}")
    assert response.status_code == 200, response.text
    plan: dict = response.json()
    assert plan["task"] == "plug_insertion" and plan["variant"] == "full"
    return plan


def test_a_plan_tree_is_drawn_node_for_node(console: ConsolePage, api: httpx.Client) -> None:
    plan = _make_plan(console, api)
    nodes, rejected = plan["tree"]["nodes"], plan["tree"]["rejected"]
    assert nodes, "the plan's tree has no node"

    tree = console.by("plan-tree")
    expect(tree).to_have_attribute("data-nodes", str(len(nodes)))
    drawn = tree.get_by_test_id("plan-node")
    expect(drawn).to_have_count(len(nodes))
    ids = {int(node.get_attribute("data-node-id") or -1) for node in drawn.all()}
    assert ids == {node["id"] for node in nodes}
    # The chosen path n_0 ... n_K: the root and one node per edge of the plan, towards the
    # leaf ranked first (a complete plan's <done> goal after them is drawn apart), each
    # edge of the plan listed below the tree.
    path = _chosen_path(plan["tree"])[: len(plan["edges"]) + 1]
    steps = {(e["parent"], e["child"]): e["text"] for e in plan["tree"]["edges"]}
    assert [steps[pair] for pair in pairwise(path)] == plan["edges"]
    on_path = tree.locator('[data-testid="plan-node"][data-on-path="true"]')
    expect(on_path).to_have_count(len(path))
    assert {int(node.get_attribute("data-node-id") or -1) for node in on_path.all()} == set(path)
    expect(console.by("plan-path").locator("li")).to_have_text(plan["edges"])
    expect(console.by("plan-status")).to_contain_text(f"{len(nodes)} nodes")
    expect(console.by("plan-execute")).to_be_enabled()

    root = next(node for node in nodes if node["parent"] is None)
    tree.locator(f'[data-testid="plan-node"][data-node-id="{root["id"]}"]').click()
    detail = console.by("plan-node-detail")
    expect(detail).to_have_attribute("data-node-id", str(root["id"]))
    expect(detail).to_contain_text(f"node n{root['id']} (depth 0, root)")

    console.shoot("plan")

    console.by("plan-show-rejected").check()
    expect(tree.get_by_test_id("plan-rejected")).to_have_count(len(rejected))
    expect(tree).to_have_attribute("data-nodes", str(len(nodes)))  # rejected ones are no nodes
    console.assert_clean()


def test_an_execution_moves_along_the_drawn_path(console: ConsolePage, api: httpx.Client) -> None:
    """System 1 runs the plan in the session it was made in; the controller's events mark
    the first edge done on the drawing and in the path list. Stopped there: the rest of
    the run would only cost time."""
    plan = _make_plan(console, api)
    with console.page.expect_response(
        lambda r: r.url.endswith("/v1/controller/executions") and r.request.method == "POST",
        timeout=wait_ms(),
    ) as started:
        console.by("plan-execute").click()
    assert started.value.status == 202, started.value.text()
    execution_id = started.value.json()["id"]
    expect(console.by("plan-status")).to_contain_text(re.compile(r"edge|finished"))

    # One edge is a few hundred control ticks of the flow-matching policy on the CPU.
    console.wait_attribute_at_least("plan-tree", "data-progress", 1, base_s=600)
    path = console.by("plan-path").locator("li")
    expect(path.first).to_have_attribute("data-state", "done")
    expect(path.first).to_have_text(plan["edges"][0])
    first = _chosen_path(plan["tree"])[:2]
    expect(console.by("plan-tree").locator(f'[data-edge="{first[0]}-{first[1]}"]')).to_have_class(
        re.compile(r"\bdone\b")
    )
    stopped = api.post(f"/v1/controller/executions/{execution_id}/stop")
    assert stopped.status_code == 200, stopped.text
    expect(console.by("plan-status")).to_contain_text(re.compile(r"finished|aborted"))
    console.assert_clean()
