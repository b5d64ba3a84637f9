"""Real controller checkpoints for the integration tests, made in seconds: two scripted
plug-insertion demonstrations recorded on the real physics, a small policy trained on them
for a few steps, saved in the `<task>-<policy>` layout `make train` writes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

TASK = "plug_insertion"


def recorded_demonstrations(count: int = 2) -> list[dict[str, Any]]:
    from pipelines.vine_data.episode import record_episode
    from pipelines.vine_data.plans import plan_demos

    episodes = []
    for plan in plan_demos(TASK, 40):
        if plan.operator != 0:  # the most precise operator: its insertions succeed
            continue
        episode = record_episode(plan, boxes="projection")
        if episode["outcome"]["status"] == "success":
            episodes.append(episode)
        if len(episodes) == count:
            return episodes
    raise RuntimeError("no successful scripted demonstration in 40 tries")


def tiny_controller_checkpoints(directory: Path) -> tuple[Path, list[dict[str, Any]]]:
    import torch

    from services.controller.engine.checkpoint import save_checkpoint
    from services.controller.engine.dataset import build_frames
    from services.controller.engine.policy import PolicyConfig
    from services.controller.engine.training import TrainingConfig, train_policy
    from services.controller.train import FEATURES, feature_spec

    torch.set_num_threads(1)
    episodes = recorded_demonstrations()
    for name in FEATURES:
        spec = feature_spec(name, episodes)
        frames = build_frames(episodes, spec, horizon=16)
        config = PolicyConfig(
            spec.state_dim,
            spec.condition_dim,
            hidden_dim=64,
            context_dim=32,
            done_blind=(spec.progress_index,),
        )
        training = TrainingConfig(steps=60, batch_size=64, eval_frames=256)
        policy, normalizer, metrics = train_policy(frames, frames, config, training)
        save_checkpoint(
            directory / f"{TASK}-{name}",
            policy,
            normalizer,
            spec,
            {"task": TASK, "policy_name": name, "metrics": metrics},
        )
    return directory, episodes
