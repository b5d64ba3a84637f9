"""The three System 2 variants of the ablation (section 3.5, Table 3.1), by name.

    chain  no branching, no failure data: success traces only, LM loss only, greedy search
           (B = k = 1).
    tree   tree search without failure data, "scoring with confidence": success traces
           only, LM loss only; a leaf is scored by the LM's confidence in its path.
    full   tree search + failure-conditioned value: successes and failures, LM loss plus the
           expectile value loss; a leaf is scored by the learned V.

For `tree` the seed does not define "confidence"; here it is the geometric mean of the edge
probabilities P(e | n) along the path from the root (a length-normalised plan likelihood,
so deeper leaves are not penalised merely for being deeper). It does not say whether the
rest of a plan can be done, so the plan is traced from a complete leaf when the tree holds
one (plan_selection.py).
"""

from __future__ import annotations

from dataclasses import dataclass

LEAF_SCORES = ("confidence", "value")


@dataclass(frozen=True)
class Variant:
    name: str
    train_on_failures: bool
    value_loss: bool
    leaf_score: str  # one of LEAF_SCORES
    greedy: bool  # Chain: one proposal, one frontier node

    def __post_init__(self) -> None:
        if self.leaf_score not in LEAF_SCORES:
            raise ValueError(f"leaf_score {self.leaf_score!r}; known: {', '.join(LEAF_SCORES)}")


VARIANTS: dict[str, Variant] = {
    "chain": Variant(
        "chain", train_on_failures=False, value_loss=False, leaf_score="confidence", greedy=True
    ),
    "tree": Variant(
        "tree", train_on_failures=False, value_loss=False, leaf_score="confidence", greedy=False
    ),
    "full": Variant(
        "full", train_on_failures=True, value_loss=True, leaf_score="value", greedy=False
    ),
}


def get_variant(name: str) -> Variant:
    try:
        return VARIANTS[name]
    except KeyError:
        raise KeyError(f"unknown planner variant {name!r}; known: {', '.join(VARIANTS)}") from None
