"""The value objective of System 2: first-exit TD targets, the asymmetric expectile loss and
the EMA target network (section 3.4.3 "Node Evaluation", App. B Eq. B.5).

Convention for tau_e. Section 3.4.3 writes L2^{tau_e}(u) = |tau_e - 1(u < 0)| u^2 with
u = y_k - V_theta and tau_e = 0.7, and says it "discourages overestimation"; App. B writes
the same rho_tau(y_k - V_theta) and asks for a *pessimistic* level tau < 0.5 that "penalizes
positive residuals V_theta - y_k more than negative ones". Read literally with
u = y - V, tau = 0.7 would weigh *under*-estimation 0.7 and over-estimation 0.3 (an upper,
optimistic expectile as in IQL). The two texts agree on the intent, so here `tau_e` is the
weight of the overestimation side, i.e. the residual is taken as u = V_theta - y_k:

    loss(V, y) = tau_e * (V - y)^2        if V > y   (overestimation)
               = (1 - tau_e) * (V - y)^2  otherwise

With the default tau_e = 0.7 this is exactly App. B's rho_tau(y - V) at tau = 1 - tau_e =
0.3 < 0.5: a conservative (lower-expectile) value, as both texts intend. tau_e = 0.5 is
half the MSE.
"""

from __future__ import annotations

import torch
from torch import nn

DEFAULT_TAU_E = 0.7  # weight of overestimation (see the module docstring)
DEFAULT_GAMMA = 0.99
DEFAULT_EMA_DECAY = 0.995


def expectile_loss(
    prediction: torch.Tensor,
    target: torch.Tensor,
    tau_e: float = DEFAULT_TAU_E,
    weight: torch.Tensor | None = None,
) -> torch.Tensor:
    """Mean asymmetric squared error; `tau_e` > 0.5 penalizes V above its target more."""
    if not 0.0 < tau_e < 1.0:
        raise ValueError(f"tau_e must be in (0, 1), got {tau_e}")
    residual = prediction - target.detach()
    side = torch.where(residual > 0, tau_e, 1.0 - tau_e)
    loss = side * residual.square()
    if weight is None:
        return loss.mean()
    return (loss * weight).sum() / weight.sum().clamp_min(1e-8)


def first_exit_targets(
    rewards: torch.Tensor,
    terminals: torch.Tensor,
    next_values: torch.Tensor,
    gamma: float = DEFAULT_GAMMA,
) -> torch.Tensor:
    """y_k = r_k + gamma (1 - term_k) V_theta'(n_{k+1}) (App. B): 1 on entering the goal set,
    0 on entering the failure set, the discounted target-network value otherwise.

    The seed asks for gamma in (0, 1) in section 3.4.3 and notes in App. B (Eq. B.4) that
    gamma = 1 makes V exactly Pr(tau_G < tau_F), while gamma < 1 only rescales it by a factor
    that depends on the time to success; gamma = 1 is allowed here for that reason.
    """
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"gamma must be in (0, 1], got {gamma}")
    continuing = 1.0 - terminals.to(next_values.dtype)
    return (rewards + gamma * continuing * next_values.detach()).clamp(0.0, 1.0)


@torch.no_grad()
def ema_update(target: nn.Module, online: nn.Module, decay: float = DEFAULT_EMA_DECAY) -> None:
    """theta' <- decay * theta' + (1 - decay) * theta; buffers are copied."""
    if not 0.0 <= decay <= 1.0:
        raise ValueError(f"decay must be in [0, 1], got {decay}")
    for t, o in zip(target.parameters(), online.parameters(), strict=True):
        t.lerp_(o, 1.0 - decay)
    for tb, ob in zip(target.buffers(), online.buffers(), strict=True):
        tb.copy_(ob)
