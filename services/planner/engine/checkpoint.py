"""Planner checkpoints: safe formats only, no pickled objects.

<dir>/manifest.json      format, backbone config, variant, training config, metrics
<dir>/model.safetensors  the online network's weights (LM and value heads); for the
                         pretrained-lora backbone only the trained tensors (adapters,
                         embeddings, heads), the manifest naming the frozen base
<dir>/tokenizer.json     the vocabulary
<dir>/grammar.json       the subgoal forms the consistency filter knows
<dir>/drafter.json       the world model's draft table (drafter.py; optional: without it a
                         node is decoded a token per forward, to the same text)
<dir>/training_state.pt  resumption only: step, optimizer, EMA target, RNG (tensors and
                         plain containers, read back with torch.load(weights_only=True))
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file, save_file

from services.planner.engine.grammar.subgoal_grammar import SubgoalGrammar
from services.planner.engine.model.backbones import PlannerNetwork, backbone_entry, load_network
from services.planner.engine.model.drafter import NgramDrafter
from services.planner.engine.search.decoding import LearnedSearchModel
from services.planner.engine.text.tokenizer import PlannerTokenizer
from shared.atomic_files import write_json_atomic

FORMAT = "vine-planner-checkpoint/1"
MANIFEST, WEIGHTS, TOKENIZER, GRAMMAR, DRAFTER = (
    "manifest.json",
    "model.safetensors",
    "tokenizer.json",
    "grammar.json",
    "drafter.json",
)
TRAINING_STATE = "training_state.pt"


@dataclass
class LoadedPlanner:
    model: PlannerNetwork
    tokenizer: PlannerTokenizer
    grammar: SubgoalGrammar
    manifest: dict[str, Any]
    drafter: NgramDrafter | None = None

    @property
    def variant(self) -> str:
        return str(self.manifest["variant"])

    def search_model(self, **options: Any) -> LearnedSearchModel:
        options.setdefault("grammar", self.grammar)
        return LearnedSearchModel(self.model, self.tokenizer, drafter=self.drafter, **options)


def save_checkpoint(
    directory: Path,
    model: PlannerNetwork,
    tokenizer: PlannerTokenizer,
    grammar: SubgoalGrammar,
    *,
    variant: str,
    drafter: NgramDrafter | None = None,
    extra: dict[str, Any] | None = None,
) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    weights = {k: v.detach().contiguous().cpu() for k, v in model.state_dict().items()}
    save_file(weights, str(directory / WEIGHTS), metadata={"format": FORMAT})
    write_json_atomic(directory / TOKENIZER, tokenizer.to_json())
    write_json_atomic(directory / GRAMMAR, grammar.to_json())
    if drafter is not None:
        save_drafter(directory, drafter)
    manifest = {"format": FORMAT, "variant": variant, "backbone": backbone_entry(model)}
    write_json_atomic(directory / MANIFEST, {**manifest, **(extra or {})})
    return directory


def load_checkpoint(directory: Path, device: str = "cpu") -> LoadedPlanner:
    manifest = json.loads((directory / MANIFEST).read_text())
    if manifest.get("format") != FORMAT:
        raise ValueError(f"{directory} is not a planner checkpoint ({manifest.get('format')!r})")
    model = load_network(manifest["backbone"], load_file(str(directory / WEIGHTS)))
    model.to(device).eval()
    return LoadedPlanner(
        model,
        PlannerTokenizer.load(directory / TOKENIZER),
        SubgoalGrammar.from_json(json.loads((directory / GRAMMAR).read_text())),
        manifest,
        load_drafter(directory),
    )


def save_drafter(directory: Path, drafter: NgramDrafter) -> None:
    write_json_atomic(directory / DRAFTER, drafter.to_json(), indent=None)  # ~10k short lists


def load_drafter(directory: Path) -> NgramDrafter | None:
    path = directory / DRAFTER
    return NgramDrafter.from_json(json.loads(path.read_text())) if path.exists() else None


def save_training_state(directory: Path, state: dict[str, Any]) -> None:
    partial = directory / (TRAINING_STATE + ".partial")
    torch.save(state, partial)
    os.replace(partial, directory / TRAINING_STATE)  # a killed run keeps the previous state


def load_training_state(directory: Path) -> dict[str, Any] | None:
    path = directory / TRAINING_STATE
    if not path.exists():
        return None
    state: dict[str, Any] = torch.load(path, map_location="cpu", weights_only=True)
    return state
