"""The scorer's prefix cache: recent shared prompt prefixes with their KV tensors, every
token's log-probability (and top alternatives) and the distribution after the last token.

The persona infuser scores candidates in hundreds of requests that open with the same
~250-token system prompt; keeping the prefix's logprobs next to its KV (unlike
`prefix_cache.py`, which only generation reads) lets a later request skip that prefill and
still return a logprob for every prompt token. Entries hold references, never copies: the
scorer only concatenates and expands these tensors, never writes into them.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass

import torch

from services.llm.engine.prefix_cache import Layers, common_prefix

# The most alternatives a request may ask for (`logprobs` is at most 5 on the wire); a
# prefix keeps this many so any later request can be answered from it.
MAX_TOP = 5


@dataclass(frozen=True)
class ScoredPrefix:
    ids: tuple[int, ...]
    layers: Layers  # per layer (keys, values), batch 1, len(ids) positions
    logprobs: torch.Tensor  # (len,) float32: token i given tokens < i; [0] is NaN
    top_values: torch.Tensor  # (len, MAX_TOP): alternatives for token i; row 0 unused
    top_ids: torch.Tensor  # (len, MAX_TOP)
    next_logprobs: torch.Tensor  # (vocab,) float32: the distribution after the last token

    def known(self, ids: Sequence[int], count: int) -> tuple[torch.Tensor, ...]:
        """Logprobs and top alternatives of tokens `0 .. count - 1` of `ids`, which agree
        with this entry on its first `count - 1` tokens; `count` may be one past the entry
        (that token's come from the distribution after it)."""
        head = min(count, len(self.ids))
        values, top_values, top_ids = (
            self.logprobs[:head],
            self.top_values[:head],
            self.top_ids[:head],
        )
        if count > len(self.ids):
            after = self.next_logprobs
            alternatives = after.topk(MAX_TOP)
            values = torch.cat([values, after[ids[head]].reshape(1)])
            top_values = torch.cat([top_values, alternatives.values[None]])
            top_ids = torch.cat([top_ids, alternatives.indices[None]])
        return values, top_values, top_ids


@dataclass(frozen=True)
class PrefixHit:
    """A cached entry whose KV covers the first `reused` tokens of the prefix asked for;
    it also knows the logprobs of tokens `0 .. reused` (`ScoredPrefix.known`)."""

    entry: ScoredPrefix
    reused: int


class ScoredPrefixCache:
    def __init__(self, entries: int = 8, min_tokens: int = 16) -> None:
        self.entries = entries
        self.min_tokens = min_tokens
        self._store: OrderedDict[tuple[int, ...], ScoredPrefix] = OrderedDict()
        self.hits = 0
        self.reused_tokens = 0

    def lookup(self, ids: Sequence[int]) -> PrefixHit | None:
        """The entry that leaves the fewest tokens of `ids` to prefill. An entry that is
        wholly a prefix of `ids` gives its KV and the distribution after it; one that parts
        from `ids` at position m gives KV for m - 1 tokens only (re-running token m - 1
        yields the distribution over token m, which the entry does not hold)."""
        best: PrefixHit | None = None
        for key, entry in self._store.items():
            shared = common_prefix(key, ids)
            hit = PrefixHit(entry, shared if shared == len(key) else shared - 1)
            if hit.reused >= self.min_tokens and (best is None or hit.reused > best.reused):
                best = hit
        if best is not None:
            self._store.move_to_end(best.entry.ids)
            self.hits += 1
            self.reused_tokens += best.reused
        return best

    def store(self, entry: ScoredPrefix) -> None:
        if self.entries <= 0:
            return
        self._store[entry.ids] = entry
        self._store.move_to_end(entry.ids)
        while len(self._store) > self.entries:
            self._store.popitem(last=False)
