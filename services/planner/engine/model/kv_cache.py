"""The attention cache of incremental decoding: per-layer keys and values in buffers with room
to grow, prompts shared by the rows that continue them, and the attention over both.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F


class LayerCache:
    """One layer's keys and values for incremental decoding, in buffers with room to grow:
    a decode step writes its one position in place (the buffer doubles when full).
    Concatenating the past with each new token instead copies the whole cache every step,
    which profiled at 70% of a beam search's time. A cache is extended in place, so only the
    one a forward returns may be used again (`select` and `join` copy into fresh buffers)."""

    __slots__ = ("keys", "length", "values")

    def __init__(self, keys: torch.Tensor, values: torch.Tensor, length: int) -> None:
        self.keys, self.values, self.length = keys, values, length

    @classmethod
    def allocate(cls, rows: int, like: torch.Tensor, capacity: int, length: int = 0) -> LayerCache:
        """`rows` rows of `capacity` positions with the heads and head size of `like`,
        uninitialised: the caller writes the first `length` (attention reads no further,
        and what the key mask hides there must still be finite). Zeroing the buffers was a
        tenth of a search's time."""
        _, heads, _, dim = like.shape
        shape = (rows, heads, capacity, dim)
        return cls(like.new_empty(shape), like.new_empty(shape), length)

    def extend(self, k: torch.Tensor, v: torch.Tensor) -> LayerCache:
        end = self.length + k.shape[2]
        keys, values = self.keys, self.values
        if end > keys.shape[2]:
            grown = LayerCache.allocate(keys.shape[0], keys, max(2 * keys.shape[2], end + 64))
            grown.keys[:, :, : self.length] = keys[:, :, : self.length]
            grown.values[:, :, : self.length] = values[:, :, : self.length]
            keys, values = grown.keys, grown.values
        keys[:, :, self.length : end] = k
        values[:, :, self.length : end] = v
        return LayerCache(keys, values, end)

    def filled(self) -> tuple[torch.Tensor, torch.Tensor]:
        return self.keys[:, :, : self.length], self.values[:, :, : self.length]

    def select(self, index: torch.Tensor) -> LayerCache:
        """The rows `index` (beams that go on), in fresh buffers."""
        n = self.length
        out = LayerCache.allocate(len(index), self.keys, self.keys.shape[2], n)
        out.keys[:, :, :n] = self.keys[:, :, :n].index_select(0, index)
        out.values[:, :, :n] = self.values[:, :, :n].index_select(0, index)
        return out

    def row(self, i: int, keep: torch.Tensor) -> LayerCache:
        """Row `i` alone, compact: the positions `keep` (bool, one per filled position)
        marks, padding dropped."""
        n = self.length
        keys = self.keys[i : i + 1, :, :n][:, :, keep]
        return LayerCache(keys, self.values[i : i + 1, :, :n][:, :, keep], int(keep.sum()))

    @staticmethod
    def join(rows: Sequence[LayerCache], width: int, spare: int = 64) -> LayerCache:
        """Single-row caches as one batch, each right-aligned at `width` (left padding,
        zeros, for the key mask to hide)."""
        out = LayerCache.allocate(len(rows), rows[0].keys, width + spare, width)
        out.keys[:, :, :width].zero_()
        out.values[:, :, :width].zero_()
        for i, r in enumerate(rows):
            out.keys[i, :, width - r.length : width] = r.keys[0, :, : r.length]
            out.values[i, :, width - r.length : width] = r.values[0, :, : r.length]
        return out


class SharedPromptCache:
    """One layer's cache for rows in groups that continue the same prompt (the beams of one
    beam search, the children of one parent, node queries on one base): each prompt's keys
    and values are kept once (`prompts`, left-padded, `prompt_mask` False on the padding),
    and only what each row adds after its prompt is kept per row (`own`; row r continues
    prompt r // group). Attention reads a prompt's keys once for its whole group instead of
    once per row: with the prompt copied into every row, reading those copies was most of
    a decode step (24 beams over ~400 cached positions). The key mask and the positions a
    forward gets cover the rows' own positions only; `length` counts those. The prompts'
    additive mask (`prompt_bias`) is built once, not at every step of every layer."""

    __slots__ = ("group", "own", "prompt_bias", "prompt_mask", "prompts")

    def __init__(
        self,
        prompts: LayerCache,
        prompt_mask: torch.Tensor,
        own: LayerCache,
        group: int,
        prompt_bias: torch.Tensor | None = None,
    ) -> None:
        self.prompts, self.prompt_mask, self.own, self.group = prompts, prompt_mask, own, group
        self.prompt_bias = (
            additive_mask(prompt_mask[:, None, None, :], prompts.keys.dtype)
            if prompt_bias is None
            else prompt_bias
        )

    @classmethod
    def start(cls, rows: Sequence[LayerCache], group: int, spare: int = 64) -> SharedPromptCache:
        """Single-row caches (`LayerCache.row`'s) as the prompts of `group` rows each."""
        lengths = torch.tensor([r.length for r in rows])
        width = int(lengths.max())
        prompts = LayerCache.join(rows, width, spare=0)
        mask = torch.arange(width)[None, :] >= (width - lengths)[:, None]
        own = LayerCache.allocate(len(rows) * group, prompts.keys, spare)
        return cls(prompts, mask, own, group)

    @property
    def length(self) -> int:
        return self.own.length

    def extend(self, k: torch.Tensor, v: torch.Tensor) -> SharedPromptCache:
        return SharedPromptCache(
            self.prompts, self.prompt_mask, self.own.extend(k, v), self.group, self.prompt_bias
        )

    def select(self, index: torch.Tensor) -> SharedPromptCache:
        """The rows `index`, each taken from a row of its own group (beams of one search
        only replace one another): the prompts stay where they are."""
        groups = torch.arange(len(index)) // self.group
        if len(index) != self.own.keys.shape[0] or not torch.equal(index // self.group, groups):
            raise ValueError("a shared prompt's rows can only be reordered within their group")
        return SharedPromptCache(
            self.prompts, self.prompt_mask, self.own.select(index), self.group, self.prompt_bias
        )

    def row(self, i: int, keep: torch.Tensor) -> LayerCache:
        """Row `i` alone, compact: its prompt without the padding, then the positions of its
        own that `keep` marks."""
        p = i // self.group
        prompt = self.prompts.row(p, self.prompt_mask[p])
        own = self.own.row(i, keep)
        keys = torch.cat([prompt.keys, own.keys], dim=2)
        return LayerCache(keys, torch.cat([prompt.values, own.values], dim=2), keys.shape[2])

    def attend(self, q: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
        """Softmax attention of `q` (rows, heads, length, dim) over the row's prompt and its
        own positions (after `extend`), `mask` (`attention_mask`'s additive one, or a bool
        one, over the latter): each
        part attended alone, then the two joined by their softmax mass (log-sum-exp), so it
        equals attention over the prompt copied into the row. Grouped-query heads (fewer
        key heads than query heads) read their key head as in SDPA."""
        rows, heads, length, dim = q.shape
        g, kv_heads = self.group, self.own.keys.shape[1]
        span = heads // kv_heads * length  # queries per key head and row
        own_keys, own_values = self.own.filled()
        if mask is None:  # a plain causal pass: the prompt, then the new tokens in order
            n_own = own_keys.shape[2]
            mask = torch.ones(length, n_own, dtype=torch.bool).tril(n_own - length)
        own_bias = additive_mask(mask if mask.dim() == 4 else mask[None, None], q.dtype)
        if heads != kv_heads:  # each key head's queries: its query heads' rows, stacked
            own_bias = own_bias.repeat(1, 1, heads // kv_heads, 1)
        per_row = q.reshape(rows, kv_heads, span, dim)
        from_own, mass_own = _attention_with_mass(per_row, own_keys, own_values, own_bias)
        # a group's queries as one matrix: the prompt's keys are read once per group
        grouped = per_row.view(rows // g, g, kv_heads, span, dim).transpose(1, 2)
        grouped = grouped.reshape(rows // g, kv_heads, g * span, dim)
        from_prompt, mass_prompt = _attention_with_mass(
            grouped, *self.prompts.filled(), self.prompt_bias
        )
        from_prompt = from_prompt.view(rows // g, kv_heads, g, span, dim).transpose(1, 2)
        mass_prompt = mass_prompt.view(rows // g, kv_heads, g, span).transpose(1, 2)
        share = torch.sigmoid(mass_prompt.reshape(rows, kv_heads, span) - mass_own)[..., None]
        out = from_own + share * (from_prompt.reshape(rows, kv_heads, span, dim) - from_own)
        return out.reshape(rows, heads, length, dim)


# PyTorch's CPU flash-attention kernel, which SDPA calls on the CPU; unlike SDPA it also
# returns each query's log-sum-exp, which joining two attentions needs.
_FLASH_WITH_LSE = getattr(torch.ops.aten, "_scaled_dot_product_flash_attention_for_cpu", None)


def additive_mask(mask: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
    """A bool mask (True: attend) as the additive one attention adds to its scores (0 and
    -inf), as SDPA turns a bool mask into; an additive mask is returned as it is. Built
    once per forward and read by every layer: SDPA would otherwise convert the bool mask in
    each layer."""
    if mask.dtype != torch.bool:
        return mask
    return torch.zeros(mask.shape, dtype=dtype, device=mask.device).masked_fill_(~mask, -torch.inf)


def _attention_with_mass(
    q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, bias: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Softmax attention (scale 1/sqrt(dim)) with the additive mask `bias` (broadcastable to
    (batch, heads, queries, keys); each query keeps one key at least), and the log-sum-exp
    of each query's kept scores."""
    if _FLASH_WITH_LSE is not None and q.device.type == "cpu":
        out, mass = _FLASH_WITH_LSE(q, k, v, attn_mask=bias)[:2]
        return out, mass
    scores = q @ k.transpose(-1, -2) * q.shape[-1] ** -0.5 + bias
    mass = scores.logsumexp(dim=-1)
    return (scores - mass[..., None]).exp() @ v, mass


LayerState = LayerCache | SharedPromptCache
KVCache = list[LayerState]


def cached_attention(
    q: torch.Tensor,
    k: torch.Tensor,
    v: torch.Tensor,
    past: LayerState | None,
    mask: torch.Tensor | None,
    capacity: int,
    *,
    dropout: float = 0.0,
    gqa: bool = False,
) -> tuple[torch.Tensor, LayerState | None]:
    """One layer's attention with its cache: `k`, `v` join `past` (a new cache of
    `capacity` positions when there is none and `capacity` > 0); `mask` is
    `attention_mask`'s. Returns the output (rows, heads, length, dim) and the cache."""
    if isinstance(past, SharedPromptCache):
        shared = past.extend(k, v)
        return shared.attend(q, mask), shared
    present: LayerState | None = None
    if past is None and capacity:
        past = LayerCache.allocate(k.shape[0], k, capacity)
    if past is not None:
        present = past.extend(k, v)
        k, v = present.filled()
    out = F.scaled_dot_product_attention(
        q, k, v, attn_mask=mask, is_causal=mask is None, dropout_p=dropout, enable_gqa=gqa
    )
    return out, present
