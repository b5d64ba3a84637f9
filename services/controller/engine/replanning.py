"""Switching to the next best branch of System 2's tree (section 3.5.6): when the monitor
trips at edge k, the edge being executed is down-weighted (never chosen again) and the plan
continues from the same node n_k to the best leaf left below it, best by the rule the plan
itself was selected with: the planner ranks every leaf (`rank`, 0 for the plan's own), so a
plan picked by `weakest`, or complete-first under LM confidence, switches by that rule too.
A tree without ranks (a plan stored before they were kept) descends greedily by Q. Works on
the tree's JSON form, as the planner service returns it."""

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

    def _best_leaf_below(self, node: int) -> list[int] | None:
        """The path from `node` (left out) to its best-ranked leaf outside the abandoned
        branches, or None when no leaf there is ranked."""
        best: tuple[int, list[int]] | None = None
        stack: list[tuple[int, list[int]]] = [(node, [])]
        while stack:
            at, path = stack.pop()
            for c in self.children[at]:
                if c in self.abandoned:
                    continue
                rank = self.nodes[c].get("rank")
                if self.children[c]:
                    stack.append((c, [*path, c]))
                elif rank is not None and (best is None or rank < best[0]):
                    best = (rank, [*path, c])
        return best[1] if best else None

    def _greedy_by_q(self, node: int) -> list[int]:
        path: list[int] = []
        while (child := self._best_child(node)) is not None:
            path.append(child)
            node = child
        return path

    def next_best(self, k: int) -> list[PlanStep] | None:
        """The steps from n_k on the best branch other than those abandoned, or None."""
        if k >= len(self.path):
            return None
        if k + 1 < len(self.path):
            self.abandoned.add(self.path[k + 1])
        node = self.path[k]
        below = self._best_leaf_below(node)
        if below is None:
            below = self._greedy_by_q(node)
        steps: list[PlanStep] = []
        for child in below:
            text = self.edges[child]["text"]
            if text == DONE_EDGE:
                break
            steps.append(PlanStep(text, self.nodes[child]["scene"]))
        if not steps:
            return None
        self.path = self.path[: k + 1] + below
        return steps
