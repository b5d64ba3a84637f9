"""The lookahead tree T = (N, E) of section 3.4.3 and the search result, as plain dataclasses
that serialise to JSON (`to_json`), so a service can return the whole tree and draw it.

Every node keeps its V (the learned value, or the LM confidence for the Tree and Chain
variants), its visit count N, sum W and running mean Q = W / N (Algorithm 1, line 7); every
edge its probability P(e | n) and its score S = alpha Q(n_p) + (1 - alpha) P(e | n_p)
(line 5). Edges that failed the consistency filter are kept too, with the reason.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any


@dataclass
class TreeNode:
    id: int
    parent: int | None
    depth: int
    scene: str  # the node: a scene-graph text (predicted by the world model below the root)
    history: list[str]  # edges from the root (after any executed before the search)
    value: float  # V(n)
    visits: int = 0  # N(n)
    total: float = 0.0  # W(n)
    q: float = 0.0  # Q(n) = W(n) / N(n)
    terminal: bool = False  # reached through <done>: the planner says the goal is reached
    # expanded once and no proposal (or no child) was kept; or read as a failure (effects)
    dead_end: bool = False
    children: list[int] = field(default_factory=list)
    # where the world model's prediction missed its edge's learned effects (child_effects.py)
    effects_missed: list[str] = field(default_factory=list)
    # `- line` / `+ line`: what the repair changed in the prediction
    corrected: list[str] = field(default_factory=list)
    # a leaf's place in the plan selection's order (0: the plan's leaf); None inside the tree
    rank: int | None = None


@dataclass
class TreeEdge:
    parent: int
    child: int
    text: str
    probability: float  # P(e | n_p)
    score: float  # S(n_p, e)
    source: str = "beam"  # beam: the LM's beam search; grammar: a consistent edge it missed


@dataclass
class RejectedEdge:
    parent: int
    text: str
    probability: float
    reason: str  # why the syntactic / scene-graph check refused it


@dataclass
class SearchTree:
    nodes: list[TreeNode]
    edges: list[TreeEdge] = field(default_factory=list)
    rejected: list[RejectedEdge] = field(default_factory=list)
    iterations: int = 0  # iterations run (fewer than T when nothing was left to expand)

    def leaves(self) -> list[TreeNode]:
        return [n for n in self.nodes if not n.children]

    def path(self, node_id: int) -> list[TreeNode]:
        """Root first."""
        out = [self.nodes[node_id]]
        while out[-1].parent is not None:
            out.append(self.nodes[out[-1].parent])
        return out[::-1]

    def edge_into(self, node_id: int) -> TreeEdge:
        return next(e for e in self.edges if e.child == node_id)


@dataclass
class SearchResult:
    """The plan tau_sel = (n_0, e_0, ..., n_K) traced from the best frontier node.

    `plan` alternates node and edge texts and ends with a node; a leaf reached through
    <done> is reported as `complete` with the <done> edge left out (System 1 executes
    subgoals, and <done> leaves the scene as it is)."""

    plan: list[str]
    edges: list[str]
    complete: bool
    leaf: int
    value: float  # Q of the chosen leaf
    variant: str
    params: dict[str, Any]
    tree: SearchTree

    def to_json(self) -> dict[str, Any]:
        return asdict(self)
