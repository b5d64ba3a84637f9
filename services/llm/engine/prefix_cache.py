"""Automatic prefix caching (the idea of vLLM's, on a CPU budget): the KV tensors of the
last few prompts are kept, and a new prompt that starts with the same tokens reuses them
and prefills only the rest. CLARA's follow-up prompts extend earlier ones (the feasibility
question continues a sampled prompt, the reason continues the question, the clarifying
question continues the reason), so most of their prefill is skipped; outputs are the same
as without the cache (a test checks greedy decoding token for token).

Entries hold references to the tensors of a prefilled cache, never copies: the decode loop
only ever replaces a layer's tensors (concatenation, index selection), never writes into
them, so a stored entry cannot change under it.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from typing import Any

import torch

Layers = list[tuple[torch.Tensor, torch.Tensor]]


def common_prefix(a: Sequence[int], b: Sequence[int]) -> int:
    n = min(len(a), len(b))
    i = 0
    while i < n and a[i] == b[i]:
        i += 1
    return i


class PrefixCache:
    def __init__(self, entries: int = 16, min_tokens: int = 32) -> None:
        self.entries = entries
        self.min_tokens = min_tokens
        self._store: OrderedDict[tuple[int, ...], Layers] = OrderedDict()
        self.hits = 0
        self.reused_tokens = 0

    def lookup(self, ids: Sequence[int]) -> tuple[int, Layers | None]:
        """(tokens reusable, their per-layer keys and values); at least one token of `ids`
        is always left to prefill, so the caller gets the last position's logits."""
        best, best_layers = 0, None
        for key, layers in self._store.items():
            length = min(common_prefix(key, ids), len(ids) - 1)
            if length > best:
                best, best_layers = length, layers
        if best < self.min_tokens or best_layers is None:
            return 0, None
        self.hits += 1
        self.reused_tokens += best
        return best, [(k[..., :best, :], v[..., :best, :]) for k, v in best_layers]

    def store(self, ids: Sequence[int], cache: Any) -> None:
        if self.entries <= 0:
            return
        key = tuple(ids)
        self._store[key] = [(layer.keys, layer.values) for layer in cache.layers]
        self._store.move_to_end(key)
        while len(self._store) > self.entries:
            self._store.popitem(last=False)
