"""System 2's backbone: a causal language model with two heads on its last-layer features
(section 3.4.2): "a language-modeling head to autoregress node/edge text and a scalar value
head to predict leaf value based on the last layer feature of the language backbone".

The seed's backbone is π0 merged with PaliGemma plus LoRA adapters; the embedded default
here is a small pre-LN transformer trained from scratch on D_sys2 (CPU-sized: the default
~1M parameters train in minutes on 2 cores). It sits behind `PlannerBackbone` (backbone.py),
the port the decoders and the tree search use, as pretrained.py's pretrained causal LM with
LoRA adapters does (backbones.py names both). The value head ends in a sigmoid: V(n) is a
probability of success (Proposition 1, Eq. 3.1).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any, cast

import torch
import torch.nn.functional as F
from torch import nn

from services.planner.engine.model.backbone import CachedBackbone, _linear, _norm
from services.planner.engine.model.kv_cache import (
    KVCache,
    LayerState,
    cached_attention,
)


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
