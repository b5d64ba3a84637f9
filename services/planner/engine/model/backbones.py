"""The planner's backbones by name: how a training run builds one and how a checkpoint's
manifest (its "backbone" entry, with a "kind") and weights load one back.

    tiny             TinyCausalPlanner, a small transformer trained from scratch (the CPU
                     default; manifests without a "kind" are this one)
    pretrained-lora  PretrainedLoraPlanner, a frozen pretrained causal LM with LoRA adapters
                     (pretrained.py)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import torch

from services.planner.engine.model.pretrained import KIND as LORA_KIND
from services.planner.engine.model.pretrained import LoraConfig, PretrainedLoraPlanner
from services.planner.engine.model.tiny import BackboneConfig, TinyCausalPlanner
from services.planner.engine.text.tokenizer import PlannerTokenizer


class NetworkShape(Protocol):
    """What a backbone is built from (a TrainingConfig is one): the tiny transformer's shape,
    or the pretrained LM with its LoRA adapters."""

    def backbone(self, vocab_size: int) -> BackboneConfig: ...

    def lora(self) -> LoraConfig: ...


PlannerNetwork = TinyCausalPlanner | PretrainedLoraPlanner
TINY = "tiny"


@dataclass(frozen=True)
class Backbone:
    build: Callable[[NetworkShape, PlannerTokenizer], PlannerNetwork]
    load: Callable[[dict[str, Any], dict[str, torch.Tensor]], PlannerNetwork]


def _build_tiny(config: NetworkShape, tok: PlannerTokenizer) -> PlannerNetwork:
    return TinyCausalPlanner(config.backbone(len(tok)))


def _load_tiny(entry: dict[str, Any], weights: dict[str, torch.Tensor]) -> PlannerNetwork:
    config = BackboneConfig.from_json({k: v for k, v in entry.items() if k != "kind"})
    model = TinyCausalPlanner(config)
    model.load_state_dict(weights)
    return model


def _build_lora(config: NetworkShape, tok: PlannerTokenizer) -> PlannerNetwork:
    return PretrainedLoraPlanner.build(config.lora(), tok)


def _load_lora(entry: dict[str, Any], weights: dict[str, torch.Tensor]) -> PlannerNetwork:
    return PretrainedLoraPlanner.load(LoraConfig.from_json(entry), weights)


BACKBONES: dict[str, Backbone] = {
    TINY: Backbone(_build_tiny, _load_tiny),
    LORA_KIND: Backbone(_build_lora, _load_lora),
}


def get_backbone(kind: str) -> Backbone:
    try:
        return BACKBONES[kind]
    except KeyError:
        known = ", ".join(BACKBONES)
        raise KeyError(f"unknown planner backbone {kind!r}; known: {known}") from None


def backbone_entry(model: PlannerNetwork) -> dict[str, Any]:
    """The manifest's "backbone": the config with its kind."""
    if isinstance(model, PretrainedLoraPlanner):
        return model.config.to_json()
    return {"kind": TINY, **model.config.to_json()}


def load_network(entry: dict[str, Any], weights: dict[str, torch.Tensor]) -> PlannerNetwork:
    return get_backbone(str(entry.get("kind", TINY))).load(entry, weights)
