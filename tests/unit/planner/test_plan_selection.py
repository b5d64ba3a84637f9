"""Which leaf the plan is traced from (plan_selection.py), on hand-built trees."""

from __future__ import annotations

import pytest

from services.planner.engine.search.plan_selection import SELECTIONS, best_leaf, get_selection
from services.planner.engine.search.search_tree import SearchTree, TreeEdge, TreeNode
from services.planner.engine.search.tree_search import SearchParams


def _tree() -> SearchTree:
    """root -> a (V 0.05) -> a2 (a goal-like leaf, V 0.95); root -> b (V 0.6) -> b2 (V 0.8).
    Q as the backup leaves it on the leaves (visited once: Q = V)."""
    nodes = [
        TreeNode(0, None, 0, "root", [], 0.4, children=[1, 2]),
        TreeNode(1, 0, 1, "a", ["e_a"], 0.05, children=[3]),
        TreeNode(2, 0, 1, "b", ["e_b"], 0.6, children=[4]),
        TreeNode(3, 1, 2, "a2", ["e_a", "e_a2"], 0.95, visits=1, total=0.95, q=0.95),
        TreeNode(4, 2, 2, "b2", ["e_b", "e_b2"], 0.8, visits=1, total=0.8, q=0.8),
    ]
    edges = [
        TreeEdge(0, 1, "e_a", 0.5, 0.5),
        TreeEdge(0, 2, "e_b", 0.5, 0.5),
        TreeEdge(1, 3, "e_a2", 0.9, 0.5),
        TreeEdge(2, 4, "e_b2", 0.9, 0.5),
    ]
    return SearchTree(nodes, edges)


def test_q_is_line_8_the_leaf_with_the_highest_q() -> None:
    assert best_leaf(_tree(), "q").id == 3


def test_weakest_avoids_a_plan_through_a_node_the_value_reads_as_doomed() -> None:
    assert best_leaf(_tree(), "weakest").id == 4  # min V 0.6 against a's 0.05


def test_weakest_ranks_by_the_least_value_below_the_root() -> None:
    tree = _tree()
    tree.nodes[0].value = 0.0  # the root is on every path: it decides nothing
    tree.nodes[2].value = 0.01
    assert best_leaf(tree, "weakest").id == 3  # now b's path is the weaker one


def test_a_lone_root_is_its_own_plan() -> None:
    tree = SearchTree([TreeNode(0, None, 0, "root", [], 0.3)])
    assert all(best_leaf(tree, name).id == 0 for name in SELECTIONS)


def test_ties_go_to_complete_then_deeper_plans() -> None:
    tree = _tree()
    tree.nodes[3].value = tree.nodes[3].q = 0.8
    tree.nodes[1].value = 0.6
    tree.nodes[4].terminal = True
    assert best_leaf(tree, "q").id == 4 and best_leaf(tree, "weakest").id == 4


def test_complete_first_takes_a_terminal_leaf_over_a_higher_scored_one_that_stops_short() -> None:
    tree = _tree()
    assert best_leaf(tree, "q", complete_first=True).id == 3  # no terminal leaf: as before
    tree.nodes[4].terminal = True
    assert best_leaf(tree, "q").id == 3
    assert best_leaf(tree, "q", complete_first=True).id == 4
    assert best_leaf(tree, "weakest", complete_first=True).id == 4


def test_an_unknown_selection_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown selection 'best'"):
        get_selection("best")
    with pytest.raises(ValueError, match="unknown selection"):
        SearchParams(selection="best")
