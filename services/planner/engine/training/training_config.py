"""The configuration of a System 2 training run (training.py): optimisation, the value
objective's gamma / tau_e / EMA decay (section 3.4.3, App. B), the held-out split and the
backbone. The defaults fit 2 CPU cores: the tiny backbone, ~1M parameters, a 512-token
context (the longest D_sys2 trace of plug insertion is ~470 tokens).
`backbone_kind="pretrained-lora"` takes a pretrained causal LM instead (`pretrained`:
"smollm2", the packaged one, or a local transformers folder) with LoRA adapters of rank
`lora_rank` (pretrained.py); `device` ("cuda" where there is one) is where the run trains.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from services.planner.engine.model.pretrained import LoraConfig
from services.planner.engine.model.tiny import BackboneConfig
from services.planner.engine.training.expectile_loss import (
    DEFAULT_EMA_DECAY,
    DEFAULT_GAMMA,
    DEFAULT_TAU_E,
)
from services.planner.engine.variants import get_variant

# may change between a run and its resumption
_BOOKKEEPING = ("checkpoint_every", "log_every", "device")
_PRETRAINED_ONLY = ("backbone_kind", "pretrained", "lora_rank", "lora_alpha")


@dataclass(frozen=True)
class TrainingConfig:
    variant: str = "full"
    epochs: float = 8.0
    steps: int | None = None  # overrides epochs
    batch_size: int = 16
    learning_rate: float = 1e-3
    warmup_steps: int = 50
    weight_decay: float = 0.01
    grad_clip: float = 1.0
    value_weight: float = 1.0  # lambda of L_LM + lambda L_val
    gamma: float = DEFAULT_GAMMA
    tau_e: float = DEFAULT_TAU_E  # weight of overestimation, see expectile_loss.py
    ema_decay: float = DEFAULT_EMA_DECAY
    holdout_fraction: float = 0.2
    # each varying name word of a transition swapped for a placeholder at this rate, redrawn
    # every epoch (novel_names.py: how the planner writes names it never saw)
    name_dropout: float = 0.2
    seed: int = 0
    d_model: int = 128
    n_layers: int = 4
    n_heads: int = 4
    context_length: int = 512
    dropout: float = 0.0
    backbone_kind: str = "tiny"  # a name in backbones.BACKBONES
    pretrained: str = "smollm2"  # pretrained-lora only: the base LM
    lora_rank: int = 8
    lora_alpha: float = 16.0
    device: str = "cpu"
    checkpoint_every: int = 100
    log_every: int = 10

    def __post_init__(self) -> None:
        get_variant(self.variant)
        from services.planner.engine.model.backbones import get_backbone

        get_backbone(self.backbone_kind)
        for name in ("batch_size", "checkpoint_every", "log_every"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")
        if self.epochs <= 0 and self.steps is None:
            raise ValueError(f"epochs must be positive, got {self.epochs}")
        if not 0.0 <= self.name_dropout < 1.0:
            raise ValueError(f"name_dropout must be in [0, 1), got {self.name_dropout}")
        if self.steps is not None and self.steps < 1:
            raise ValueError(f"steps must be at least 1, got {self.steps}")

    def backbone(self, vocab_size: int) -> BackboneConfig:
        return BackboneConfig(
            vocab_size,
            self.d_model,
            self.n_layers,
            self.n_heads,
            self.context_length,
            dropout=self.dropout,
        )

    def lora(self) -> LoraConfig:
        return LoraConfig(
            base=self.pretrained,
            rank=self.lora_rank,
            alpha=self.lora_alpha,
            dropout=self.dropout,
            context_length=self.context_length,
        )

    def total_steps(self, items: int) -> int:
        return self.steps or max(1, math.ceil(self.epochs * math.ceil(items / self.batch_size)))

    def identity(self) -> dict[str, Any]:
        """What a resumed run must share with the saved one. The pretrained backbone's fields
        count only when it is used, so a tiny run resumes across their introduction."""
        skipped = set(_BOOKKEEPING)
        if self.backbone_kind == "tiny":
            skipped |= set(_PRETRAINED_ONLY)
        return {k: v for k, v in asdict(self).items() if k not in skipped}
