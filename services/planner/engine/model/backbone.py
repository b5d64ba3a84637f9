"""The port the decoders and the tree search use (`PlannerBackbone`), and `CachedBackbone`,
what the tiny transformer and the pretrained LM with LoRA adapters share behind it: the
two heads on the last layer's features (section 3.4.2), positions, the attention mask and
the layer caches.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import Any, NamedTuple, Protocol

import torch
import torch.nn.functional as F
from torch import nn

from services.planner.engine.model.kv_cache import (
    KVCache,
    LayerCache,
    SharedPromptCache,
    additive_mask,
)


class BackboneOutput(NamedTuple):
    logits: torch.Tensor  # (batch, length, vocab): next-token logits at every position
    values: torch.Tensor  # (batch, length) in (0, 1): V read at every position
    cache: Any  # opaque past state for incremental decoding (a KVCache here)


class PlannerBackbone(Protocol):
    """The planner's view of a backbone: `TinyCausalPlanner` here and, for users with the
    compute, `pretrained.PretrainedLoraPlanner` (a pretrained causal LM from transformers with
    LoRA adapters). Both keep their cache as a list of `LayerCache`, one per layer.
    """

    @property
    def context_length(self) -> int: ...

    def forward_planner(
        self,
        input_ids: torch.Tensor,
        cache: Any = None,
        *,
        positions: torch.Tensor | None = None,
        key_mask: torch.Tensor | None = None,
        last_only: bool = False,
        with_values: bool = True,
    ) -> BackboneOutput: ...

    def reorder_cache(self, cache: Any, index: torch.Tensor) -> Any:
        """The cache's rows `index` (where its prompts are shared: `index` keeps every row
        in its group)."""
        ...

    def cache_rows(self, cache: Any, key_mask: torch.Tensor) -> list[Any]:
        """Each row's own cache: the positions its `key_mask` row keeps, in order, without
        the padding (so a prompt computed once in a batch can be reused by later ones)."""
        ...

    def join_caches(self, rows: Sequence[Any], width: int) -> Any:
        """`cache_rows`' caches as one left-padded batch, each row ending at `width`."""
        ...

    def share_prompts(self, rows: Sequence[Any], group: int) -> Any:
        """`cache_rows`' caches as the prompts of `len(rows) * group` rows, `group`
        consecutive rows continuing each, kept once. A forward on it takes the key mask and
        positions of what the rows add after their prompts."""
        ...


def attention_mask(
    length: int,
    offset: int,
    key_mask: torch.Tensor | None,
    device: torch.device,
    dtype: torch.dtype = torch.float32,
) -> torch.Tensor | None:
    """Which keys each of `length` queries after `offset` cached positions sees: every key
    up to its own position, none that `key_mask` (b, offset + length) marks as padding; as
    the additive mask (0 where seen, -inf elsewhere) attention adds to its scores. Built
    once per forward, shared by every layer. None: a plain causal pass."""
    if not offset and key_mask is None:
        return None
    mask = torch.ones(length, offset + length, dtype=torch.bool, device=device)
    mask = mask.tril(diagonal=offset)
    if key_mask is not None:
        mask = mask[None, None] & key_mask[:, None, None, :]
        # a padding query would see no key at all: let it see itself (its output is never
        # read) so softmax stays finite
        own = torch.zeros_like(mask)
        own[..., torch.arange(length), offset + torch.arange(length)] = True
        mask = mask | own
    return additive_mask(mask, dtype)


# The layers' modules are called through their functional ops: a search runs ~300 forwards
# of small ops, where nn.Module's per-call overhead was 6-9% of a K = 4 plug insertion
# search (the same weights, the same arithmetic, the same plans).
def _linear(layer: nn.Linear, x: torch.Tensor) -> torch.Tensor:
    return F.linear(x, layer.weight, layer.bias)


def _norm(layer: nn.LayerNorm, x: torch.Tensor) -> torch.Tensor:
    return F.layer_norm(x, layer.normalized_shape, layer.weight, layer.bias, layer.eps)


class CachedBackbone(abc.ABC):
    """What both backbones share: the `PlannerBackbone` calls, positions and the attention
    mask, the two heads on the last layer's features, and the handling of a cache that is a
    list of `LayerCache`, one per layer. A backbone supplies `_layers` (embedding, its
    layers, the final norm) and has `config.context_length`, `lm_head` and `value_head`."""

    config: Any
    lm_head: nn.Linear
    value_head: nn.Module

    @abc.abstractmethod
    def _layers(
        self,
        input_ids: torch.Tensor,
        positions: torch.Tensor,
        cache: KVCache | None,
        mask: torch.Tensor | None,
        capacity: int,
    ) -> tuple[torch.Tensor, KVCache]:
        """The final norm's features of `input_ids` at `positions` and the layers' caches
        (a new cache of `capacity` positions where `cache` is None and `capacity` > 0)."""

    def hidden_states(
        self,
        input_ids: torch.Tensor,
        cache: KVCache | None = None,
        positions: torch.Tensor | None = None,
        key_mask: torch.Tensor | None = None,
        *,
        with_cache: bool = False,
    ) -> tuple[torch.Tensor, KVCache]:
        """The features both heads read, and the cache."""
        offset = cache[0].length if cache else 0
        length = input_ids.shape[1]
        if positions is None:
            positions = torch.arange(offset, offset + length, device=input_ids.device)
        # positions, not columns: a batch's padding may take columns no row's tokens use
        if int(positions.max()) >= self.context_length:
            raise ValueError(
                f"{int(positions.max()) + 1} tokens exceed the context of {self.context_length}"
            )
        mask = attention_mask(length, offset, key_mask, input_ids.device, self.lm_head.weight.dtype)
        capacity = length + 64 if with_cache else 0
        return self._layers(input_ids, positions, cache, mask, capacity)

    def _run(
        self,
        input_ids: torch.Tensor,
        cache: KVCache | None,
        positions: torch.Tensor | None,
        key_mask: torch.Tensor | None,
        *,
        with_cache: bool,
        last_only: bool = False,
        with_values: bool = True,
    ) -> BackboneOutput:
        h, present = self.hidden_states(
            input_ids, cache, positions, key_mask, with_cache=with_cache
        )
        if last_only:
            h = h[:, -1:]
        values = (
            torch.sigmoid(self.value_head(h).squeeze(-1))
            if with_values
            else h.new_full(h.shape[:2], torch.nan)
        )
        return BackboneOutput(self.lm_head(h), values, present or None)

    @property
    def context_length(self) -> int:
        return int(self.config.context_length)

    def forward_planner(
        self,
        input_ids: torch.Tensor,
        cache: Any = None,
        *,
        positions: torch.Tensor | None = None,
        key_mask: torch.Tensor | None = None,
        last_only: bool = False,
        with_values: bool = True,
    ) -> BackboneOutput:
        """`positions` (b, length) and `key_mask` (b, cached + length) batch left-padded
        prompts of different lengths: each row's tokens keep the positions they would have
        alone, and no query attends to padding. Returns a cache to decode on from. What a
        decoder does not read is not computed: `last_only` reads the heads at the last
        position only (length 1 in the output), `with_values=False` skips V (NaN)."""
        return self._run(
            input_ids,
            cache,
            positions,
            key_mask,
            with_cache=True,
            last_only=last_only,
            with_values=with_values,
        )

    def forward(self, input_ids: torch.Tensor) -> BackboneOutput:
        """Training's full-sequence pass: no cache."""
        return self._run(input_ids, None, None, None, with_cache=False)

    def reorder_cache(self, cache: Any, index: torch.Tensor) -> KVCache:
        return [layer.select(index) for layer in cache]

    def cache_rows(self, cache: Any, key_mask: torch.Tensor) -> list[KVCache]:
        return [[layer.row(i, key_mask[i]) for layer in cache] for i in range(len(key_mask))]

    def join_caches(self, rows: Sequence[Any], width: int) -> KVCache:
        return [LayerCache.join([r[layer] for r in rows], width) for layer in range(len(rows[0]))]

    def share_prompts(self, rows: Sequence[Any], group: int) -> KVCache:
        return [
            SharedPromptCache.start([r[layer] for r in rows], group)
            for layer in range(len(rows[0]))
        ]
