"""The flow-matching action-chunk policy and its done head (section 3.4.4).

    A^tau = tau A + (1 - tau) eps,   eps ~ N(0, I),   u(A^tau | A) = A - eps
    L_flow = || v_theta(A^tau, s, l, e_k, n_{k+1}) - u ||^2
    inference: A^0 ~ N(0, sigma0^2 I);  A^{tau + delta} = A^tau + delta v_theta(A^tau, ...)
    p_done = beta_theta(s, l, e_k, n_{k+1})

Actions are predicted in a normalised space: the 7 arm targets as offsets from the targets
the arm is tracking now (divided by their per-joint spread in the data), the gripper command
centred (and decided open or closed when decoded). `ActionNormalizer` maps both ways and is
stored with the checkpoint.

The network is CPU-sized: one context MLP over (state, condition) shared by the velocity
field and the done head, so one query's context is computed once for every flow step and
every sample.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from services.controller.engine.features import ACTION_DIM, ARM_JOINTS


@dataclass(frozen=True)
class PolicyConfig:
    state_dim: int
    condition_dim: int
    horizon: int = 16  # H: actions per chunk
    action_dim: int = ACTION_DIM
    context_dim: int = 256
    hidden_dim: int = 512
    depth: int = 3
    time_dim: int = 32
    # State features the done head does not see (their index in the state vector): the
    # edge's progress. Given it, the head learns "a grasp is done after ~90 ticks" and, in
    # closed loop, ends a grasp whose lift has not happened yet (seen in probes).
    done_blind: tuple[int, ...] = ()

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> PolicyConfig:
        return cls(**{**data, "done_blind": tuple(data.get("done_blind", ()))})


@dataclass
class ActionNormalizer:
    """Offsets of the arm targets from the current joints, scaled per joint; gripper - 0.5."""

    arm_scale: np.ndarray  # (7,)
    state_mean: np.ndarray  # (state_dim,)
    state_std: np.ndarray

    def encode_actions(self, actions: np.ndarray, qpos: np.ndarray) -> np.ndarray:
        """(..., H, 8) absolute actions -> normalised, relative to `qpos` (..., 7)."""
        out = np.empty_like(actions, dtype=np.float32)
        out[..., :ARM_JOINTS] = (actions[..., :ARM_JOINTS] - qpos[..., None, :]) / self.arm_scale
        out[..., ARM_JOINTS] = actions[..., ARM_JOINTS] - 0.5
        return out

    def decode_actions(self, normalised: np.ndarray, qpos: np.ndarray) -> np.ndarray:
        out = np.empty_like(normalised, dtype=np.float64)
        out[..., :ARM_JOINTS] = normalised[..., :ARM_JOINTS] * self.arm_scale + qpos[..., None, :]
        # Every demonstrated gripper command is open (0) or closed (1), and the command is fed
        # back as state: a sampled 0.3 left as is reads as "closing" on the next query and
        # drifts the gripper shut (seen in closed loop), so it is decided, not blended.
        out[..., ARM_JOINTS] = (normalised[..., ARM_JOINTS] + 0.5 >= 0.5).astype(np.float64)
        return out

    def encode_state(self, state: np.ndarray) -> np.ndarray:
        return ((state - self.state_mean) / self.state_std).astype(np.float32)

    def to_tensors(self) -> dict[str, torch.Tensor]:
        return {
            "norm.arm_scale": torch.from_numpy(self.arm_scale.astype(np.float32)),
            "norm.state_mean": torch.from_numpy(self.state_mean.astype(np.float32)),
            "norm.state_std": torch.from_numpy(self.state_std.astype(np.float32)),
        }

    @classmethod
    def from_tensors(cls, tensors: dict[str, torch.Tensor]) -> ActionNormalizer:
        return cls(
            tensors["norm.arm_scale"].numpy(),
            tensors["norm.state_mean"].numpy(),
            tensors["norm.state_std"].numpy(),
        )


def _mlp(width_in: int, hidden: int, width_out: int, depth: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    width = width_in
    for _ in range(depth):
        layers += [nn.Linear(width, hidden), nn.SiLU()]
        width = hidden
    layers.append(nn.Linear(width, width_out))
    return nn.Sequential(*layers)


def time_embedding(tau: torch.Tensor, dim: int) -> torch.Tensor:
    half = dim // 2
    freqs = torch.exp(-math.log(1000.0) * torch.arange(half, dtype=torch.float32) / half)
    angles = tau[:, None] * freqs[None, :] * 100.0
    return torch.cat([torch.sin(angles), torch.cos(angles)], dim=-1)


class FlowMatchingPolicy(nn.Module):
    def __init__(self, config: PolicyConfig) -> None:
        super().__init__()
        self.config = config
        chunk = config.horizon * config.action_dim
        self.context = _mlp(
            config.state_dim + config.condition_dim, config.hidden_dim, config.context_dim, 2
        )
        self.velocity = _mlp(
            chunk + config.time_dim + config.context_dim, config.hidden_dim, chunk, config.depth
        )
        self.done_head = _mlp(config.context_dim, config.hidden_dim // 2, 1, 1)

    def encode(self, state: torch.Tensor, condition: torch.Tensor) -> torch.Tensor:
        return self.context(torch.cat([state, condition], dim=-1))

    def velocity_at(
        self, noisy: torch.Tensor, tau: torch.Tensor, context: torch.Tensor
    ) -> torch.Tensor:
        """v_theta(A^tau, ...): `noisy` (B, H, D), `tau` (B,), `context` (B, C)."""
        flat = noisy.flatten(1)
        t = time_embedding(tau, self.config.time_dim)
        out = self.velocity(torch.cat([flat, t, context], dim=-1))
        return out.view_as(noisy)

    def done_logit(
        self,
        state: torch.Tensor,
        condition: torch.Tensor,
        context: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """beta_theta's logit. The shared context is reused (`context`) unless the head is
        blind to some features, which it then reads as their mean (0, normalised)."""
        if self.config.done_blind:
            state = state.clone()
            state[:, list(self.config.done_blind)] = 0.0
            context = self.encode(state, condition)
        elif context is None:
            context = self.encode(state, condition)
        return self.done_head(context).squeeze(-1)

    @torch.no_grad()
    def sample(
        self,
        state: torch.Tensor,
        condition: torch.Tensor,
        *,
        samples: int = 1,
        steps: int = 10,
        sigma0: float = 1.0,
        generator: torch.Generator | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Chunks (B, samples, H, D) by Euler integration from tau = 0 to 1 in `steps`
        delta-steps, and p_done (B,). All samples of all queries run as one batch."""
        context = self.encode(state, condition)
        batch = state.shape[0]
        rows = context.repeat_interleave(samples, dim=0)
        shape = (batch * samples, self.config.horizon, self.config.action_dim)
        chunk = torch.randn(shape, generator=generator) * sigma0
        delta = 1.0 / steps
        for i in range(steps):
            tau = torch.full((shape[0],), i * delta)
            chunk = chunk + delta * self.velocity_at(chunk, tau, rows)
        p_done = torch.sigmoid(self.done_logit(state, condition, context))
        return chunk.view(batch, samples, *shape[1:]), p_done


def flow_matching_loss(
    policy: FlowMatchingPolicy,
    context: torch.Tensor,
    target: torch.Tensor,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """L_flow on a batch of normalised target chunks (B, H, D)."""
    eps = torch.randn(target.shape, generator=generator)
    tau = torch.rand(target.shape[0], generator=generator)
    noisy = tau[:, None, None] * target + (1 - tau[:, None, None]) * eps
    predicted = policy.velocity_at(noisy, tau, context)
    return ((predicted - (target - eps)) ** 2).mean()


def focal_loss(
    logits: torch.Tensor, labels: torch.Tensor, alpha: float = 0.75, gamma: float = 2.0
) -> torch.Tensor:
    """L_done: -alpha (1 - p)^gamma log p on positives and, symmetrically,
    -(1 - alpha) p^gamma log(1 - p) on negatives (the seed writes the positive term; the
    negative one is the standard focal loss it names, without which p_done -> 1 is optimal)."""
    p = torch.sigmoid(logits)
    log_p = nn.functional.logsigmoid(logits)
    log_not_p = nn.functional.logsigmoid(-logits)
    positive = -alpha * (1 - p) ** gamma * log_p
    negative = -(1 - alpha) * p**gamma * log_not_p
    return torch.where(labels > 0.5, positive, negative).mean()
