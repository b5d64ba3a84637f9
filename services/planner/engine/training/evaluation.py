"""Held-out metrics of a trained planner, on episodes it was not trained on.

- `lm_loss`: mean next-token loss on the held-out traces the variant would train on
  (successes only for Chain and Tree).
- `value_accuracy`: V(n_k) >= 0.5 against the episode's outcome, over every held-out
  transition, successes and failures: the Monte Carlo reading of Proposition 1 (V is the
  probability of reaching G before F from n_k under the demonstrators' behaviour). Also the
  Brier score and the mean V on successful and on failed episodes. Reported only for
  variants that train V (Full); the others leave the value head untrained.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch

from services.planner.engine.data.dataset import Transition, successful_only
from services.planner.engine.model.backbones import PlannerNetwork
from services.planner.engine.search.decoding import batched_values
from services.planner.engine.text.sequences import node_query
from services.planner.engine.text.tokenizer import PlannerTokenizer
from services.planner.engine.training.objective import lm_loss
from services.planner.engine.training.training_data import build_items, collate
from services.planner.engine.variants import Variant


@torch.no_grad()
def heldout_lm_loss(
    model: PlannerNetwork,
    tok: PlannerTokenizer,
    transitions: Sequence[Transition],
    batch_size: int = 16,
) -> float | None:
    items = [
        it
        for it in build_items(transitions, tok, model.context_length)
        if any(it.sequence.loss_mask)
    ]
    total, count = 0.0, 0
    for start in range(0, len(items), batch_size):
        batch = collate(items[start : start + batch_size], tok.pad_id)
        tokens = int(batch.loss_mask[:, 1:].sum())
        total += float(lm_loss(model(batch.ids).logits, batch.ids, batch.loss_mask)) * tokens
        count += tokens
    return total / count if count else None


@torch.no_grad()
def value_metrics(
    model: PlannerNetwork, tok: PlannerTokenizer, transitions: Sequence[Transition]
) -> dict[str, float | None]:
    if not transitions:
        return {"value_accuracy": None, "value_brier": None}
    queries = [node_query(tok, t.context, t.node, model.context_length) for t in transitions]
    v = torch.tensor(batched_values(model, queries, tok.pad_id))
    label = torch.tensor([float(t.succeeded) for t in transitions])
    success, failure = label == 1, label == 0
    return {
        "value_accuracy": float(((v >= 0.5).float() == label).float().mean()),
        "value_brier": float((v - label).square().mean()),
        "value_mean_success": float(v[success].mean()) if success.any() else None,
        "value_mean_failure": float(v[failure].mean()) if failure.any() else None,
    }


def heldout_metrics(
    model: PlannerNetwork,
    tok: PlannerTokenizer,
    transitions: Sequence[Transition],
    variant: Variant,
) -> dict[str, Any]:
    was_training = model.training
    model.eval()
    lm_set = list(transitions) if variant.train_on_failures else successful_only(transitions)
    metrics: dict[str, Any] = {
        "episodes": len({t.key for t in transitions}),
        "transitions": len(transitions),
        "lm_loss": heldout_lm_loss(model, tok, lm_set),
    }
    if variant.value_loss:
        metrics.update(value_metrics(model, tok, transitions))
    model.train(was_training)
    return metrics
