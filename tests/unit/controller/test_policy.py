"""The flow-matching policy learns a chunk distribution; the focal loss; checkpoints."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from services.controller.engine.checkpoint import load_checkpoint, save_checkpoint
from services.controller.engine.dataset import FrameSet
from services.controller.engine.features import Condition, FeatureSpec, RobotState
from services.controller.engine.policy import FlowMatchingPolicy, PolicyConfig, focal_loss
from services.controller.engine.training import TrainingConfig, train_policy

SPEC = FeatureSpec(max_objects=1, instruction_dim=4, edge_dim=4)
H = 4


def synthetic_frames(n: int, seed: int) -> FrameSet:
    """Chunks that move joint 0 by +0.1 per step when condition[0] > 0, else -0.1."""
    rng = np.random.default_rng(seed)
    states = rng.normal(size=(n, SPEC.state_dim)).astype(np.float32)
    conditions = np.zeros((n, SPEC.condition_dim), np.float32)
    sign = rng.choice([-1.0, 1.0], size=n)
    conditions[:, 0] = sign
    reference = np.zeros((n, 7), np.float32)
    actions = np.zeros((n * H, 8), np.float32)
    for i in range(n):
        for h in range(H):
            actions[i * H + h, 0] = sign[i] * 0.1 * (h + 1)
            actions[i * H + h, 7] = 1.0 if sign[i] > 0 else 0.0
    return FrameSet(
        states=states,
        conditions=conditions,
        reference=reference,
        chunk_index=np.arange(n * H).reshape(n, H),
        actions=actions,
        done=(sign > 0).astype(np.float32),
        episodes=list(range(n)),
    )


def _trained(precision: str = "float32") -> tuple[FlowMatchingPolicy, object, dict]:
    config = PolicyConfig(
        SPEC.state_dim, SPEC.condition_dim, horizon=H, hidden_dim=64, context_dim=32
    )
    training = TrainingConfig(
        steps=400, batch_size=64, learning_rate=3e-3, eval_frames=256, precision=precision
    )
    return train_policy(synthetic_frames(512, 0), synthetic_frames(256, 1), config, training)


def test_training_learns_the_conditioned_chunks_and_the_done_head() -> None:
    torch.manual_seed(0)
    _policy, _normalizer, metrics = _trained()
    held = metrics["held_out"]
    assert held["joint_abs_error_rad"] < 0.03, held  # chunks move 0.1 .. 0.4 rad
    assert held["done_accuracy"] > 0.95, held
    assert metrics["train_frames"] == 512


def test_bfloat16_autocast_training_learns_the_same_task_into_float32_weights() -> None:
    torch.manual_seed(0)
    policy, _normalizer, metrics = _trained("bfloat16")
    held = metrics["held_out"]  # evaluated in float32, outside autocast
    assert held["joint_abs_error_rad"] < 0.03, held
    assert held["done_accuracy"] > 0.95, held
    assert {p.dtype for p in policy.parameters()} == {torch.float32}


def test_an_unknown_precision_is_refused() -> None:
    with pytest.raises(ValueError, match="precision"):
        TrainingConfig(precision="float8")


def test_focal_loss_is_small_for_confident_right_answers_and_large_for_wrong_ones() -> None:
    labels = torch.tensor([1.0, 0.0])
    right = focal_loss(torch.tensor([6.0, -6.0]), labels)
    wrong = focal_loss(torch.tensor([-6.0, 6.0]), labels)
    unsure = focal_loss(torch.tensor([0.0, 0.0]), labels)
    assert right < unsure < wrong


def test_a_checkpoint_predicts_the_same_chunks_after_loading(tmp_path: Path) -> None:
    torch.manual_seed(0)
    policy, normalizer, metrics = _trained()
    save_checkpoint(tmp_path, policy, normalizer, SPEC, {"metrics": metrics})  # type: ignore[arg-type]
    loaded = load_checkpoint(tmp_path)
    state = RobotState(
        np.zeros(7, np.float32), 0.0, 0.0, [np.zeros(7, np.float32)], eef=np.zeros(3, np.float32)
    )
    condition = Condition("do it")
    a = loaded.predict(state, condition, generator=torch.Generator().manual_seed(5))
    from services.controller.engine.checkpoint import LoadedPolicy

    b = LoadedPolicy(policy, normalizer, SPEC, {}).predict(  # type: ignore[arg-type]
        state, condition, generator=torch.Generator().manual_seed(5)
    )
    assert np.allclose(a.actions, b.actions) and a.actions.shape == (H, 8)
    assert loaded.uncertainty_threshold == metrics["held_out"]["uncertainty_threshold"]


def test_the_done_head_is_blind_to_the_features_it_is_told_to_ignore() -> None:
    torch.manual_seed(0)
    config = PolicyConfig(
        SPEC.state_dim,
        SPEC.condition_dim,
        horizon=H,
        hidden_dim=32,
        context_dim=16,
        done_blind=(SPEC.progress_index,),
    )
    policy = FlowMatchingPolicy(config)
    state = torch.randn(3, SPEC.state_dim)
    condition = torch.randn(3, SPEC.condition_dim)
    later = state.clone()
    later[:, SPEC.progress_index] += 5.0
    other = state.clone()
    other[:, 0] += 5.0
    assert torch.allclose(policy.done_logit(state, condition), policy.done_logit(later, condition))
    assert not torch.allclose(
        policy.done_logit(state, condition), policy.done_logit(other, condition)
    )
    # the velocity field still reads the progress
    context, moved = policy.encode(state, condition), policy.encode(later, condition)
    assert not torch.allclose(context, moved)
    assert PolicyConfig.from_json(config.to_json()) == config
