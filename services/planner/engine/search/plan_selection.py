"""Which leaf of the finished tree the plan is traced from (Algorithm 1, line 8;
`SearchParams.selection`). Only the pick differs: the search, its tree and every V are the
same whichever rule reads them.

Rules, by name:
- `q` (the default, Algorithm 1 exactly): the frontier leaf with the highest Q. A leaf is
  visited once, so its Q is its own V: the pick reads the last node of a plan only.
- `weakest`: the leaf whose path's least node score (V; the Tree variant's confidence) is
  highest. The value is a first-exit success probability (section 3.4.3), so a plan can be
  no likelier to succeed than from any node it passes through, and a plan that runs
  through a node the value reads as doomed is doomed however its last node reads. The
  world model can still write a goal-like leaf after such a node: on plug insertion, when
  the rectangular charger goes in first with its flap towards the next socket, every later
  insert fails, yet the child it writes at the end has all three chargers in. On 45 seen
  development scenes the committed Full planner traced a successful demonstration's
  order 35 times with `q` and 43 with `weakest`, from the same trees (docs/planner.md).

Under LM confidence (the Tree and Chain variants) complete plans come first
(`complete_first`): a confidence says how sure the LM is of the steps taken, not whether
the rest can be done, so a plan that stops short is not comparable with one that reaches
`<done>` by it. Ranked by confidence alone, Tree traced plans that stop short where Chain's were
complete (docs/history.md). A learned V is a success probability at any
node, so Full compares every leaf by it.
"""

from __future__ import annotations

from collections.abc import Callable

from services.planner.engine.search.search_tree import SearchTree, TreeNode

# (tree, leaf) -> the leaf's score; ties go to terminal, then deeper, then earlier leaves
LeafScore = Callable[[SearchTree, TreeNode], float]


def _q(tree: SearchTree, leaf: TreeNode) -> float:
    return leaf.q


def _weakest(tree: SearchTree, leaf: TreeNode) -> float:
    below_root = tree.path(leaf.id)[1:]  # the root is on every path
    return min((n.value for n in below_root), default=leaf.value)


SELECTIONS: dict[str, LeafScore] = {"q": _q, "weakest": _weakest}


def get_selection(name: str) -> LeafScore:
    try:
        return SELECTIONS[name]
    except KeyError:
        known = ", ".join(SELECTIONS)
        raise ValueError(f"unknown selection {name!r}; known: {known}") from None


def ranked_leaves(
    tree: SearchTree, selection: str = "q", *, complete_first: bool = False
) -> list[TreeNode]:
    """Every leaf, best first: the plan is traced from the first, and the replanning monitor
    switches to the best one left below the node where it trips (`TreeNode.rank`). With
    `complete_first`, the terminal leaves come first when there are any."""
    score = get_selection(selection)
    return sorted(
        tree.leaves(),
        key=lambda n: (complete_first and n.terminal, score(tree, n), n.terminal, n.depth, -n.id),
        reverse=True,
    )


def best_leaf(tree: SearchTree, selection: str = "q", *, complete_first: bool = False) -> TreeNode:
    """The leaf the plan is traced from (the first of `ranked_leaves`)."""
    return ranked_leaves(tree, selection, complete_first=complete_first)[0]
