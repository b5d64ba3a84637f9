"""The resumable state of a training run: tokenizer and grammar written when the run starts,
and every `checkpoint_every` steps the step, the online and EMA target weights, the
optimizer and the RNG (checkpoint.save_training_state). A run resumes only on the same
config and the same training episodes (its identity), so a resumed run equals an
uninterrupted one.
"""

from __future__ import annotations

import copy
import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import torch

from services.planner.engine import checkpoint as ckpt
from services.planner.engine.data.dataset import (
    Transition,
    end_scenes,
    grammar_examples,
    shortest_success,
    text_rows,
)
from services.planner.engine.grammar.subgoal_grammar import SubgoalGrammar
from services.planner.engine.model.backbones import PlannerNetwork, get_backbone
from services.planner.engine.text.tokenizer import PlannerTokenizer
from services.planner.engine.training.training_config import TrainingConfig
from services.planner.engine.variants import get_variant


def fingerprint(transitions: Sequence[Transition]) -> str:
    keys = sorted({f"{t.task}/{t.episode}" for t in transitions})
    return hashlib.sha256(json.dumps([keys, len(transitions)]).encode()).hexdigest()[:16]


@dataclass
class TrainingRun:
    tok: PlannerTokenizer
    grammar: SubgoalGrammar
    model: PlannerNetwork
    target: PlannerNetwork | None
    optimizer: torch.optim.Optimizer
    identity: str
    step: int = 0
    history: dict[str, list[float]] = field(default_factory=lambda: {"lm": [], "value": []})


def run_identity(config: TrainingConfig, train: Sequence[Transition]) -> str:
    return json.dumps({"config": config.identity(), "data": fingerprint(train)}, sort_keys=True)


def start_run(out: Path, config: TrainingConfig, train: Sequence[Transition]) -> TrainingRun:
    """A fresh run, or the one saved in `out` when it was trained on the same data and config."""
    state = ckpt.load_training_state(out)
    identity = run_identity(config, train)
    if state is not None and state["identity"] != identity:
        raise ValueError(f"{out} holds a run with another config or data; use a new directory")
    if state is None:
        tok = PlannerTokenizer.from_sys2_rows(text_rows(train))
        grammar = SubgoalGrammar.from_examples(
            grammar_examples(train), shortest_success(train), *end_scenes(train)
        )
        tok.save(out / ckpt.TOKENIZER)
        (out / ckpt.GRAMMAR).write_text(json.dumps(grammar.to_json(), indent=2))
    else:
        tok = PlannerTokenizer.load(out / ckpt.TOKENIZER)
        grammar = SubgoalGrammar.from_json(json.loads((out / ckpt.GRAMMAR).read_text()))
    torch.manual_seed(config.seed)
    model = get_backbone(config.backbone_kind).build(config, tok).to(config.device)
    target = (
        copy.deepcopy(model).requires_grad_(False)
        if get_variant(config.variant).value_loss
        else None
    )
    optimizer = torch.optim.AdamW(
        model.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay
    )
    run = TrainingRun(tok, grammar, model, target, optimizer, identity)
    if state is not None:
        model.load_state_dict(state["model"])
        if target is not None:
            target.load_state_dict(state["target"])
        optimizer.load_state_dict(state["optimizer"])
        torch.set_rng_state(state["rng"])
        run.step, run.history = int(state["step"]), state["history"]
    return run


def save_run(out: Path, run: TrainingRun) -> None:
    ckpt.save_training_state(
        out,
        {
            "identity": run.identity,
            "step": run.step,
            "model": run.model.state_dict(),
            "target": run.target.state_dict() if run.target is not None else {},
            "optimizer": run.optimizer.state_dict(),
            "rng": torch.get_rng_state(),
            "history": run.history,
        },
    )
