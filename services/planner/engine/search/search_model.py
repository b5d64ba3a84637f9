"""The port Algorithm 1 searches through: edge proposals with their probability P(e | n),
the world model's next node, and batched V (section 3.4.2's option generator, transition
model and value predictor). `decoding.LearnedSearchModel` implements it on a backbone; unit
tests implement it with a scripted stand-in, and a remote planner could too."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from services.planner.engine.text.sequences import PlanContext


@dataclass(frozen=True)
class EdgeProposal:
    text: str
    probability: float  # P(e | n, z, l, s0): the product of its token probabilities


class SearchModel(Protocol):
    def propose_edges(
        self, items: Sequence[tuple[PlanContext, str]], width: int
    ) -> list[list[EdgeProposal]]:
        """For each (context, node): up to `width` distinct edges from the node, most
        probable first (beam search; every frontier node of an iteration in one call)."""
        ...

    def predict_nodes(self, items: Sequence[tuple[PlanContext, str, str]]) -> list[str]:
        """The greedy next node for each (context of the parent, parent node, edge)."""
        ...

    def score_edges(
        self, items: Sequence[tuple[PlanContext, str, Sequence[str]]]
    ) -> list[list[float]]:
        """P(e | n) of the given edges of each (context, node, edges), in one batch."""
        ...

    def values(self, items: Sequence[tuple[PlanContext, str]]) -> list[float]:
        """V(n | z, l, s0) in [0, 1] for each (context, node), in one batch."""
        ...
