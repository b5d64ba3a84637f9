"""System 2's objective on one batch: L_LM (section 3.4.3, the token-level likelihood of the
edge given the node and of the next node given both) plus lambda * L_val, the expectile-TD
loss of App. B (Eq. B.5) against first-exit targets bootstrapped by the EMA target network.

L_LM is the mean over target tokens (the seed's expectation over traces, up to scale).
Variants without the value loss (Chain, Tree) return L_val = 0 and skip the target network.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from services.planner.engine.model.backbones import PlannerNetwork
from services.planner.engine.training.expectile_loss import expectile_loss, first_exit_targets
from services.planner.engine.training.training_data import Batch


@dataclass(frozen=True)
class LossWeights:
    value_weight: float = 1.0  # lambda
    gamma: float = 0.99
    tau_e: float = 0.7


@dataclass
class Losses:
    total: torch.Tensor
    lm: torch.Tensor
    value: torch.Tensor


def lm_loss(logits: torch.Tensor, ids: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Next-token cross-entropy where `mask` marks the targets (position t predicts t + 1)."""
    targets = mask[:, 1:]
    if not targets.any():
        return logits.sum() * 0.0
    return F.cross_entropy(logits[:, :-1][targets], ids[:, 1:][targets])


def value_targets(target_model: PlannerNetwork, batch: Batch, gamma: float) -> torch.Tensor:
    """y_k of section 3.4.3: r_k + gamma (1 - term_k) V_theta'(n_{k+1}); boundary items keep
    their fixed target."""
    next_values = torch.zeros_like(batch.rewards)
    if batch.next_rows.numel():
        with torch.no_grad():
            values = target_model(batch.next_ids).values
        next_values[batch.next_rows] = values[
            torch.arange(len(batch.next_rows)), batch.next_positions
        ]
    y = first_exit_targets(batch.rewards, batch.terminals, next_values, gamma)
    return torch.where(batch.fixed_mask, batch.fixed_targets, y)


def planner_losses(
    model: PlannerNetwork,
    target_model: PlannerNetwork | None,
    batch: Batch,
    weights: LossWeights,
) -> Losses:
    out = model(batch.ids)
    lm = lm_loss(out.logits, batch.ids, batch.loss_mask)
    if target_model is None:
        return Losses(lm, lm, torch.zeros(()))
    v = out.values[torch.arange(len(batch.ids)), batch.value_positions]
    value = expectile_loss(v, value_targets(target_model, batch, weights.gamma), weights.tau_e)
    return Losses(lm + weights.value_weight * value, lm, value)
