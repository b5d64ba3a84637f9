"""Training System 1: L_S1 = lambda_flow L_flow + lambda_done L_done on D_sys1 frames, with
AdamW, a cosine schedule and progress; then held-out metrics and the uncertainty threshold
the replanning monitor uses (a high percentile of the within-chunk variance on held-out
demonstration states: what "the policy is unsure" means for this checkpoint)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch

from services.controller.engine.dataset import FrameSet, to_tensors
from services.controller.engine.features import ARM_JOINTS
from services.controller.engine.policy import (
    ActionNormalizer,
    FlowMatchingPolicy,
    PolicyConfig,
    flow_matching_loss,
    focal_loss,
)
from services.controller.engine.uncertainty import chunk_variance


@dataclass(frozen=True)
class TrainingConfig:
    steps: int = 20000
    batch_size: int = 256
    learning_rate: float = 1e-3
    weight_decay: float = 1e-4
    lambda_flow: float = 1.0
    lambda_done: float = 1.0
    focal_alpha: float = 0.75
    focal_gamma: float = 2.0
    state_noise: float = 0.01  # std (normalised units) added to states: robustness to drift
    seed: int = 0
    eval_frames: int = 2048
    uncertainty_percentile: float = 95.0
    # The layers' matmuls under CPU autocast in bfloat16 (losses, weights and optimiser stay
    # float32): faster steps on CPUs with bf16 units (AVX512-BF16 / AMX), many times slower
    # on CPUs without them (train.py's --precision auto chooses). Inference is float32.
    precision: str = "float32"

    def __post_init__(self) -> None:
        if self.precision not in PRECISIONS:
            known = ", ".join(PRECISIONS)
            raise ValueError(f"unknown precision {self.precision!r}; known: {known}")

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


PRECISIONS = {"float32": None, "bfloat16": torch.bfloat16}
Progress = Callable[[int, dict[str, float]], None]
STATE_STD_FLOOR = 0.05


def fit_normalizer(frames: FrameSet) -> ActionNormalizer:
    rel = frames.actions[frames.chunk_index[:, -1], :ARM_JOINTS] - frames.reference
    arm_scale = np.maximum(rel.std(axis=0), 1e-3)
    # A floor on the spread: a feature that barely varies in the demonstrations (a resting
    # object's height) must not turn millimetres of closed-loop drift into many sigmas.
    std = np.maximum(frames.states.std(axis=0), STATE_STD_FLOOR)
    return ActionNormalizer(
        arm_scale=arm_scale.astype(np.float32),
        state_mean=frames.states.mean(axis=0).astype(np.float32),
        state_std=std.astype(np.float32),
    )


def _lr(config: TrainingConfig, step: int) -> float:
    warmup = min(200, config.steps // 10)
    if step < warmup:
        return config.learning_rate * (step + 1) / warmup
    progress = (step - warmup) / max(1, config.steps - warmup)
    return config.learning_rate * 0.5 * (1 + math.cos(math.pi * progress))


def training_step(
    policy: FlowMatchingPolicy,
    optimizer: torch.optim.Optimizer,
    batch: dict[str, torch.Tensor],
    config: TrainingConfig,
    generator: torch.Generator,
) -> dict[str, float]:
    """One optimiser step on a batch of `to_tensors` (state noise, the flow and done losses
    with the layers under `config.precision`, gradient clipping); the losses."""
    dtype = PRECISIONS[config.precision]
    autocast = torch.autocast("cpu", dtype=dtype or torch.float32, enabled=dtype is not None)
    state = batch["state"] + config.state_noise * torch.randn(
        batch["state"].shape, generator=generator
    )
    with autocast:
        context = policy.encode(state, batch["condition"])
        flow = flow_matching_loss(policy, context, batch["chunk"], generator)
        done_logit = policy.done_logit(state, batch["condition"], context)
    done = focal_loss(done_logit.float(), batch["done"], config.focal_alpha, config.focal_gamma)
    loss = config.lambda_flow * flow + config.lambda_done * done
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(policy.parameters(), 1.0)
    optimizer.step()
    return {"loss": loss.item(), "flow": flow.item(), "done": done.item()}


def train_policy(
    frames: FrameSet,
    held_out: FrameSet | None,
    policy_config: PolicyConfig,
    config: TrainingConfig,
    progress: Progress | None = None,
) -> tuple[FlowMatchingPolicy, ActionNormalizer, dict[str, Any]]:
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    generator = torch.Generator().manual_seed(config.seed)
    normalizer = fit_normalizer(frames)
    policy = FlowMatchingPolicy(policy_config)
    optimizer = torch.optim.AdamW(
        policy.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay
    )
    started = time.perf_counter()
    last: dict[str, float] = {}
    policy.train()
    for step in range(config.steps):
        for group in optimizer.param_groups:
            group["lr"] = _lr(config, step)
        rows = rng.integers(0, len(frames), size=config.batch_size)
        batch = to_tensors(frames, rows, normalizer)
        last = training_step(policy, optimizer, batch, config, generator)
        if progress is not None and (step % 100 == 0 or step == config.steps - 1):
            progress(step, last)
    policy.eval()
    metrics: dict[str, Any] = {
        "steps": config.steps,
        "train_seconds": round(time.perf_counter() - started, 1),
        "final_train": last,
        "train_frames": len(frames),
        "train_episodes": len(frames.episodes),
    }
    if held_out is not None and len(held_out):
        metrics["held_out"] = evaluate_policy(policy, normalizer, held_out, config)
    return policy, normalizer, metrics


@torch.no_grad()
def evaluate_policy(
    policy: FlowMatchingPolicy,
    normalizer: ActionNormalizer,
    frames: FrameSet,
    config: TrainingConfig,
    samples: int = 4,
) -> dict[str, Any]:
    """On held-out demonstrations: flow loss, the sampled chunk's joint error (rad) against
    the demonstrated chunk, done-head accuracy and recall at 0.5, and the variance
    percentile that becomes the replanning threshold."""
    rng = np.random.default_rng(config.seed + 1)
    rows = rng.choice(len(frames), size=min(config.eval_frames, len(frames)), replace=False)
    batch = to_tensors(frames, rows, normalizer)
    generator = torch.Generator().manual_seed(config.seed + 1)
    context = policy.encode(batch["state"], batch["condition"])
    flow = float(flow_matching_loss(policy, context, batch["chunk"], generator))
    chunks, p_done = policy.sample(
        batch["state"], batch["condition"], samples=samples, generator=generator
    )
    predicted = normalizer.decode_actions(chunks[:, 0].numpy(), frames.reference[rows])
    target = frames.chunks(rows)
    joint_error = np.abs(predicted[..., :ARM_JOINTS] - target[..., :ARM_JOINTS]).mean()
    gripper_error = np.abs(predicted[..., ARM_JOINTS] - target[..., ARM_JOINTS]).mean()
    labels = batch["done"].numpy() > 0.5
    said = p_done.numpy() >= 0.5
    variance = chunk_variance(chunks.numpy())
    return {
        "frames": len(rows),
        "episodes": len(frames.episodes),
        "flow_loss": round(flow, 4),
        "joint_abs_error_rad": round(float(joint_error), 5),
        "gripper_abs_error": round(float(gripper_error), 4),
        "done_accuracy": round(float((said == labels).mean()), 4),
        "done_recall": round(float(said[labels].mean()) if labels.any() else float("nan"), 4),
        "done_precision": round(float(labels[said].mean()) if said.any() else float("nan"), 4),
        "variance_p50": round(float(np.percentile(variance, 50)), 5),
        "uncertainty_threshold": round(
            float(np.percentile(variance, config.uncertainty_percentile)), 5
        ),
    }
