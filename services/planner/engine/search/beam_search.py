"""The beam search behind edge proposals (decoding.py), and the two records its forwards
pass around: a batch of rows extended by one forward (`ExtendedRows`) and a prompt's
computed state (`PromptState`). Beams are extended a token at a time over the LM head and
finished ones kept by score; the search stops once no live beam can beat the worst of
`width` finished ones (scores only fall as a beam grows) or the beams outgrow the longest
edge the grammar could let through.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import torch


class ExtendedRows(NamedTuple):
    """`_extend`'s forward: the last position's log-probabilities and V, the cache, the key
    mask (False on padding) and each row's next position."""

    logp: torch.Tensor
    values: torch.Tensor
    cache: Any
    key_mask: torch.Tensor
    next_position: torch.Tensor


@dataclass(frozen=True)
class PromptState:
    """A node query run once: the backbone's cache of it alone, the log-probabilities of
    the token after it, and V read at its last token."""

    cache: Any
    logp: torch.Tensor  # (vocab,)
    value: float
    length: int  # tokens


class BeamSearch:
    """One query's beam search state: live beams with their log-probabilities, and the
    finished edges (a beam that emitted a terminator). It stops once `width` edges have
    finished and no live beam can beat the worst of them (scores only fall as a beam grows),
    or after `budget` tokens."""

    def __init__(self, width: int, budget: int) -> None:
        self.width = width
        self.budget = budget
        self.beams: list[list[int]] = [[]]
        self.scores = torch.zeros(1)
        self.finished: list[tuple[float, list[int]]] = []
        self.over = False

    def advance(
        self, logp: torch.Tensor, rows: list[int], step: int, terminators: frozenset[int]
    ) -> list[tuple[int, int]]:
        """Take this step's log-probabilities (one row per live beam, in `rows` of the
        batch); return the (batch row, token) of each beam that goes on."""
        total = (self.scores[:, None] + logp).flatten()
        top = total.topk(min(2 * self.width, total.numel()))
        keep: list[tuple[int, int]] = []
        beams: list[list[int]] = []
        scores: list[float] = []
        for score, flat in zip(top.values.tolist(), top.indices.tolist(), strict=True):
            beam, token = divmod(flat, logp.shape[1])
            if score == -float("inf"):
                break
            if token in terminators:
                self.finished.append((score, self.beams[beam]))
            elif len(keep) < self.width and step < self.budget:
                keep.append((rows[beam], token))
                beams.append([*self.beams[beam], token])
                scores.append(score)
        self.finished.sort(key=lambda f: -f[0])
        del self.finished[self.width :]
        enough = len(self.finished) >= self.width and (
            not scores or scores[0] <= self.finished[-1][0]
        )
        if not keep or enough:
            self.over = True
            return []
        self.beams, self.scores = beams, torch.tensor(scores)
        return keep
