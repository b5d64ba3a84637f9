"""The next best branch of a plan tree, on the planner's JSON form."""

from __future__ import annotations

import pytest

from services.controller.engine.replanning import TreeBranches, plan_steps


def _node(i: int, parent: int | None, q: float) -> dict:
    return {"id": i, "parent": parent, "scene": f"scene {i}", "q": q}


TREE = {
    "nodes": [
        _node(0, None, 0.5),
        _node(1, 0, 0.9),
        _node(2, 0, 0.6),
        _node(3, 1, 0.9),
        _node(4, 2, 0.7),
        _node(5, 2, 0.2),
    ],
    "edges": [
        {"parent": 0, "child": 1, "text": "grasp(a)", "probability": 0.6},
        {"parent": 0, "child": 2, "text": "grasp(b)", "probability": 0.4},
        {"parent": 1, "child": 3, "text": "place(a, c)", "probability": 0.9},
        {"parent": 2, "child": 4, "text": "place(b, c)", "probability": 0.5},
        {"parent": 2, "child": 5, "text": "<done>", "probability": 0.5},
    ],
}


def test_the_committed_edge_is_abandoned_for_the_best_sibling_then_greedy_by_q() -> None:
    branches = TreeBranches(TREE, ["grasp(a)", "place(a, c)"])
    steps = branches.next_best(0)
    assert steps is not None
    assert [s.edge for s in steps] == ["grasp(b)", "place(b, c)"]
    assert steps[0].next_node == "scene 2"
    # on the new branch, abandoning place(b, c) leaves only <done>: nothing to execute
    assert branches.next_best(1) is None


def test_plans_alternate_nodes_and_edges() -> None:
    assert [s.edge for s in plan_steps(["n0", "e0", "n1", "e1", "n2"])] == ["e0", "e1"]
    with pytest.raises(ValueError):
        plan_steps(["n0", "e0"])


def _ranked(ranks: dict[int, int]) -> dict:
    nodes = [{**n, "rank": ranks.get(n["id"])} for n in TREE["nodes"]]
    return {**TREE, "nodes": nodes}


def test_a_ranked_tree_switches_to_the_best_ranked_leaf_left_below_the_node() -> None:
    # the planner's rule (say `weakest`) ranks the <done> leaf under grasp(b) above
    # place(b, c), though Q would descend into place(b, c)
    branches = TreeBranches(_ranked({3: 0, 5: 1, 4: 2}), ["grasp(a)", "place(a, c)"])
    steps = branches.next_best(0)
    assert steps is not None and [s.edge for s in steps] == ["grasp(b)"]
    # abandoning that <done> at node 2 leaves place(b, c), the next leaf by rank
    again = branches.next_best(1)
    assert again is not None and [s.edge for s in again] == ["place(b, c)"]


def test_leaves_under_the_abandoned_edge_are_never_taken_whatever_their_rank() -> None:
    branches = TreeBranches(_ranked({3: 0, 4: 1, 5: 2}), ["grasp(a)", "place(a, c)"])
    # at node 1 the only child is the committed place(a, c): nothing is left below it
    assert branches.next_best(1) is None
    steps = branches.next_best(0)
    assert steps is not None and [s.edge for s in steps] == ["grasp(b)", "place(b, c)"]
