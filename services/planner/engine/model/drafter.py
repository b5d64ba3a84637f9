"""Drafts for the world model's greedy decoding (speculative decoding with a verifier).

Predicting a child node is the search's longest sequential step: a scene delta is ~60
tokens (scene_delta.py), one forward each, and at 3 x 4 children a forward costs about the
same for one token as for ten (the tiny backbone is bound by its per-operation overhead,
not by arithmetic). Much of a delta is predictable from the last few tokens alone: the
object names after `- ` and `+ `, ` at (`, `box [`, relation words. This drafter is an
n-gram table of the training split's edges and deltas (the most frequent next token after
each context of 1..`order` tokens, the longest context seen wins), and decoding.py lets the
model check a whole draft in one forward, keeping the tokens it would have chosen itself
and its own token at the first disagreement. So the decoded text is what plain greedy
decoding gives: the drafter decides how many tokens a forward settles, never which.

Stored beside the weights as `drafter.json` (token ids, no pickle); a checkpoint without
one decodes a token per forward.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from typing import Any

from services.planner.engine.data.dataset import Transition
from services.planner.engine.text.scene_delta import scene_delta
from services.planner.engine.text.tokenizer import TokenCodec
from shared.scene_text import DONE_EDGE

FORMAT = "vine-planner-drafter/1"
DEFAULT_ORDER = 4  # context tokens; measured on plug insertion: ~4 tokens settled per forward


class NgramDrafter:
    def __init__(self, order: int, table: dict[tuple[int, ...], int], stops: Iterable[int]):
        if order < 1:
            raise ValueError(f"order must be at least 1, got {order}")
        self.order = order
        self.table = table
        self.stops = frozenset(stops)

    @classmethod
    def build(
        cls, sequences: Iterable[Sequence[int]], stops: Iterable[int], order: int = DEFAULT_ORDER
    ) -> NgramDrafter:
        """The table of `sequences` (each an edge, `<node>` and its delta, with `<eos>`):
        for every context of 1..order tokens, its most frequent next token (ties: the
        smaller id, so a rebuild gives the same table)."""
        counts: dict[tuple[int, ...], Counter[int]] = {}
        for seq in sequences:
            for i in range(1, len(seq)):
                for n in range(1, min(order, i) + 1):
                    counts.setdefault(tuple(seq[i - n : i]), Counter())[seq[i]] += 1
        table = {k: min(c, key=lambda t: (-c[t], t)) for k, c in counts.items()}
        return cls(order, table, stops)

    def draft(self, context: Sequence[int], limit: int) -> list[int]:
        """Up to `limit` tokens that may follow `context`, ending early at a stop token or
        where no context of the table matches."""
        out: list[int] = []
        recent = list(context[-self.order :])
        while len(out) < limit:
            token = next(
                (
                    self.table[key]
                    for n in range(min(self.order, len(recent)), 0, -1)
                    if (key := tuple(recent[-n:])) in self.table
                ),
                None,
            )
            if token is None:
                break
            out.append(token)
            if token in self.stops:
                break
            recent = [*recent[1 - self.order :], token] if self.order > 1 else [token]
        return out

    def to_json(self) -> dict[str, Any]:
        entries = sorted([*key, token] for key, token in self.table.items())
        stops = sorted(self.stops)
        return {"format": FORMAT, "order": self.order, "stops": stops, "entries": entries}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> NgramDrafter:
        if data.get("format") != FORMAT:
            raise ValueError(f"not a drafter ({data.get('format')!r})")
        table = {tuple(e[:-1]): int(e[-1]) for e in data["entries"]}
        return cls(int(data["order"]), table, data["stops"])


def build_drafter(train: Iterable[Transition], tok: TokenCodec) -> NgramDrafter:
    """The drafter of a training split: every transition's edge, `<node>` and delta, as the
    world model is trained to write them (sequences.transition_sequence)."""
    sequences = [_written(t, tok) for t in train if t.edge != DONE_EDGE]
    return NgramDrafter.build(sequences, tok.special_ids)


def _written(t: Transition, tok: TokenCodec) -> list[int]:
    delta = tok.encode(scene_delta(t.node, t.next_node))
    return [*tok.encode(t.edge), tok.node_id, *delta, tok.eos_id]
