"""Switching to the next best branch of System 2's tree (section 3.5.6): when the monitor
trips at edge k, the edge being executed is down-weighted (never chosen again) and the plan
continues from the same node n_k along its best remaining child, then greedily by Q down to
a leaf. Works on the tree's JSON form, as the planner service returns it."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from services.controller.engine.executor import PlanStep

DONE_EDGE = "<done>"


def plan_steps(plan: Sequence[str]) -> list[PlanStep]:
    """[n0, e0, n1, e1, ..., nK] -> the (e_k, n_{k+1}) pairs System 1 executes."""
    if len(plan) % 2 == 0:
        raise ValueError("a plan alternates node and edge texts and ends with a node")
    return [PlanStep(plan[i], plan[i + 1]) for i in range(1, len(plan), 2)]


class TreeBranches:
    def __init__(self, tree: Mapping[str, Any], plan_edges: Sequence[str]) -> None:
        self.nodes = {int(n["id"]): n for n in tree["nodes"]}
        self.edges = {int(e["child"]): e for e in tree["edges"]}
        self.children: dict[int, list[int]] = {i: [] for i in self.nodes}
        for e in tree["edges"]:
            self.children[int(e["parent"])].append(int(e["child"]))
        self.root = next(i for i, n in self.nodes.items() if n["parent"] is None)
        self.path = [self.root]  # the tree nodes of the committed plan, root first
        for edge in plan_edges:
            child = self._child(self.path[-1], edge)
            if child is None:
                break
            self.path.append(child)
        self.abandoned: set[int] = set()

    def _child(self, node: int, edge: str) -> int | None:
        for c in self.children[node]:
            if self.edges[c]["text"] == edge:
                return c
        return None

    def _best_child(self, node: int) -> int | None:
        options = [c for c in self.children[node] if c not in self.abandoned]
        if not options:
            return None
        return max(options, key=lambda c: (self.nodes[c]["q"], self.edges[c]["probability"]))

    def next_best(self, k: int) -> list[PlanStep] | None:
        """The steps from n_k on the best branch other than those abandoned, or None."""
        if k >= len(self.path):
            return None
        if k + 1 < len(self.path):
            self.abandoned.add(self.path[k + 1])
        node = self.path[k]
        steps: list[PlanStep] = []
        chain = self.path[: k + 1]
        while (child := self._best_child(node)) is not None:
            text = self.edges[child]["text"]
            chain.append(child)
            node = child
            if text == DONE_EDGE:
                break
            steps.append(PlanStep(text, self.nodes[child]["scene"]))
        if not steps:
            return None
        self.path = chain
        return steps
