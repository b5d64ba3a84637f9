"""System 2's backbone: a causal language model with two heads on its last-layer features
(section 3.4.2): "a language-modeling head to autoregress node/edge text and a scalar value
head to predict leaf value based on the last layer feature of the language backbone".

The seed's backbone is π0 merged with PaliGemma plus LoRA adapters; the embedded default
here is a small pre-LN transformer trained from scratch on D_sys2 (CPU-sized: the default
~1M parameters train in minutes on 2 cores). `PlannerBackbone` is the port the decoders and
the tree search use; pretrained.py puts a pretrained causal LM with LoRA adapters behind it
(backbones.py names both). The value
head ends in a sigmoid: V(n) is a probability of success (Proposition 1, Eq. 3.1).
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any, NamedTuple, Protocol, cast

import torch
import torch.nn.functional as F
from torch import nn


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


@dataclass(frozen=True)
class BackboneConfig:
    vocab_size: int
    d_model: int = 128
    n_layers: int = 4
    n_heads: int = 4
    context_length: int = 512
    ffn_multiplier: int = 4
    dropout: float = 0.0

    def __post_init__(self) -> None:
        for name in ("vocab_size", "d_model", "n_layers", "n_heads", "context_length"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.d_model % self.n_heads:
            raise ValueError(f"d_model={self.d_model} is not divisible by n_heads={self.n_heads}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {self.dropout}")

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> BackboneConfig:
        return cls(**data)


class CausalSelfAttention(nn.Module):
    def __init__(self, config: BackboneConfig) -> None:
        super().__init__()
        self.n_heads = config.n_heads
        self.qkv = nn.Linear(config.d_model, 3 * config.d_model)
        self.proj = nn.Linear(config.d_model, config.d_model)
        self.dropout = config.dropout

    def forward(
        self,
        x: torch.Tensor,
        past: LayerState | None,
        mask: torch.Tensor | None = None,
        capacity: int = 0,
    ) -> tuple[torch.Tensor, LayerState | None]:
        """`mask` (attention_mask's): None for a plain causal pass. `capacity` > 0 with no
        `past` starts a cache of that many positions."""
        b, length, d = x.shape
        q, k, v = (
            t.view(b, length, self.n_heads, d // self.n_heads).transpose(1, 2)
            for t in _linear(self.qkv, x).split(d, dim=2)
        )
        out, present = cached_attention(
            q, k, v, past, mask, capacity, dropout=self.dropout if self.training else 0.0
        )
        return _linear(self.proj, out.transpose(1, 2).reshape(b, length, d)), present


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


class Block(nn.Module):
    def __init__(self, config: BackboneConfig) -> None:
        super().__init__()
        hidden = config.ffn_multiplier * config.d_model
        self.ln1 = nn.LayerNorm(config.d_model)
        self.attn = CausalSelfAttention(config)
        self.ln2 = nn.LayerNorm(config.d_model)
        self.mlp = nn.Sequential(
            nn.Linear(config.d_model, hidden),
            nn.GELU(),
            nn.Linear(hidden, config.d_model),
            nn.Dropout(config.dropout),
        )
        self.dropout = config.dropout  # the mlp's, applied functionally in forward

    def forward(
        self,
        x: torch.Tensor,
        past: LayerState | None,
        mask: torch.Tensor | None = None,
        capacity: int = 0,
    ) -> tuple[torch.Tensor, LayerState | None]:
        attended, present = self.attn.forward(_norm(self.ln1, x), past, mask, capacity)
        x = x + attended
        up, down = cast(nn.Linear, self.mlp[0]), cast(nn.Linear, self.mlp[2])
        hidden = _linear(down, F.gelu(_linear(up, _norm(self.ln2, x))))
        return x + F.dropout(hidden, self.dropout, self.training), present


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


class TinyCausalPlanner(CachedBackbone, nn.Module):
    """The embedded backbone: token + learned position embeddings, pre-LN blocks, an LM head
    and a value head (two layers, then a sigmoid) on the final layer norm's features."""

    def __init__(self, config: BackboneConfig) -> None:
        super().__init__()
        self.config = config
        self.token_embedding = nn.Embedding(config.vocab_size, config.d_model)
        self.position_embedding = nn.Embedding(config.context_length, config.d_model)
        self.blocks = nn.ModuleList(Block(config) for _ in range(config.n_layers))
        self.ln_f = nn.LayerNorm(config.d_model)
        self.lm_head = nn.Linear(config.d_model, config.vocab_size, bias=False)
        self.value_head = nn.Sequential(
            nn.Linear(config.d_model, config.d_model), nn.GELU(), nn.Linear(config.d_model, 1)
        )
        self.apply(self._init)
        for module in self.modules():  # GPT-2's scaled init of the residual projections
            if isinstance(module, CausalSelfAttention):
                nn.init.normal_(module.proj.weight, std=0.02 / math.sqrt(2 * config.n_layers))

    @staticmethod
    def _init(module: nn.Module) -> None:
        if isinstance(module, nn.Linear | nn.Embedding):
            nn.init.normal_(module.weight, std=0.02)
        if isinstance(module, nn.Linear) and module.bias is not None:
            nn.init.zeros_(module.bias)

    def _layers(
        self,
        input_ids: torch.Tensor,
        positions: torch.Tensor,
        cache: KVCache | None,
        mask: torch.Tensor | None,
        capacity: int,
    ) -> tuple[torch.Tensor, KVCache]:
        x = F.embedding(input_ids, self.token_embedding.weight)
        x = x + F.embedding(positions, self.position_embedding.weight)
        present: KVCache = []
        for i, block in enumerate(cast(Sequence[Block], self.blocks)):
            x, layer = block.forward(x, cache[i] if cache else None, mask, capacity)
            if layer is not None:
                present.append(layer)
        return _norm(self.ln_f, x), present


def parameter_count(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
