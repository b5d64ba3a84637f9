"""Controller checkpoints, safe formats only:

<dir>/manifest.json      format, policy config, feature spec, execution defaults, metrics,
                         provenance (command, data)
<dir>/model.safetensors  the policy's weights and the normaliser's tensors
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors.torch import load_file, save_file

from services.controller.engine.camera import EdgeGeometry, edge_geometry, scene_geometry
from services.controller.engine.features import (
    Condition,
    FeatureSpec,
    RobotState,
    encode_condition,
    encode_state,
)
from services.controller.engine.policy import ActionNormalizer, FlowMatchingPolicy, PolicyConfig
from services.controller.engine.uncertainty import chunk_variance
from shared.atomic_files import write_json_atomic
from shared.scene_text import read_subgoal

FORMAT = "vine-controller-checkpoint/1"
# sigma0 of an executed chunk's start noise unless a caller says otherwise (executor.py says
# why it is below 1); the openpi stream and the executions share it
NOISE_SCALE = 0.3
MANIFEST, WEIGHTS = "manifest.json", "model.safetensors"


@dataclass(frozen=True)
class ChunkPrediction:
    actions: np.ndarray  # (H, 8) absolute joint targets and gripper command
    samples: np.ndarray  # (samples, H, 8) every sampled chunk, absolute
    p_done: float
    variance: float  # within-chunk variance across samples (normalised units)


@dataclass
class LoadedPolicy:
    policy: FlowMatchingPolicy
    normalizer: ActionNormalizer
    spec: FeatureSpec
    manifest: dict[str, Any]

    @property
    def horizon(self) -> int:
        return self.policy.config.horizon

    def edge_geometry(self, condition: Condition, state: RobotState) -> EdgeGeometry:
        """Where the edge acts (camera.py), matched in its start node: call it where the edge
        starts. Empty for a policy without the features, or an edge without arguments. The
        flat policy's (FeatureSpec.scene_points) is its start scene's fixtures."""
        task = str(self.manifest.get("task", ""))
        if self.spec.scene_points:
            return scene_geometry(task, condition.node, list(state.objects), self.spec.scene_points)
        if not self.spec.eef_relative or not condition.edge:
            return EdgeGeometry()
        return edge_geometry(
            task,
            condition.edge,
            condition.node,
            condition.next_node,
            list(state.objects),
            self.spec.goal_shift(read_subgoal(condition.edge).verb),
            self.spec.goal_plane(read_subgoal(condition.edge).verb),
        )

    @property
    def uncertainty_threshold(self) -> float:
        held = self.manifest.get("metrics", {}).get("held_out", {})
        return float(held.get("uncertainty_threshold", float("inf")))

    def predict(
        self,
        state: RobotState,
        condition: Condition,
        *,
        samples: int = 1,
        steps: int = 10,
        noise_scale: float = NOISE_SCALE,
        generator: torch.Generator | None = None,
    ) -> ChunkPrediction:
        """The chunk to execute, drawn from a start noise of std `noise_scale`, and, with
        `samples` > 1, that many chunks from the learned distribution itself (std 1) whose
        spread is the uncertainty monitor's variance: a lower noise for the executed chunk
        must not hide the spread the monitor's threshold was calibrated on."""
        s = torch.from_numpy(self.normalizer.encode_state(encode_state(self.spec, state))[None])
        c = torch.from_numpy(encode_condition(self.spec, condition)[None])
        reference = np.asarray(state.target)[None]
        chunk, p_done = self.policy.sample(
            s, c, samples=1, steps=steps, sigma0=noise_scale, generator=generator
        )
        actions = self.normalizer.decode_actions(chunk[0].numpy(), reference)[0]
        if samples == 1:
            return ChunkPrediction(actions, actions[None], float(p_done[0]), 0.0)
        spread, _ = self.policy.sample(s, c, samples=samples, steps=steps, generator=generator)
        normalised = spread[0].numpy()
        return ChunkPrediction(
            actions=actions,
            samples=self.normalizer.decode_actions(normalised, reference),
            p_done=float(p_done[0]),
            variance=float(chunk_variance(normalised[None])[0]),
        )

    @torch.no_grad()
    def done_probability(self, state: RobotState, condition: Condition) -> float:
        """p_done alone (the done head on the shared context; no flow steps)."""
        s = self.normalizer.encode_state(encode_state(self.spec, state))[None]
        c = encode_condition(self.spec, condition)[None]
        logit = self.policy.done_logit(torch.from_numpy(s), torch.from_numpy(c))
        return float(torch.sigmoid(logit)[0])


def save_checkpoint(
    directory: Path,
    policy: FlowMatchingPolicy,
    normalizer: ActionNormalizer,
    spec: FeatureSpec,
    extra: dict[str, Any] | None = None,
) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    weights = {f"policy.{k}": v.detach().contiguous() for k, v in policy.state_dict().items()}
    weights.update(normalizer.to_tensors())
    partial = directory / (WEIGHTS + ".partial")
    save_file(weights, str(partial), metadata={"format": FORMAT})
    os.replace(partial, directory / WEIGHTS)
    manifest = {
        "format": FORMAT,
        "policy": policy.config.to_json(),
        "features": spec.to_json(),
        **(extra or {}),
    }
    write_json_atomic(directory / MANIFEST, manifest)  # last: a folder with a manifest is complete
    return directory


def load_checkpoint(directory: Path) -> LoadedPolicy:
    manifest = json.loads((directory / MANIFEST).read_text())
    if manifest.get("format") != FORMAT:
        raise ValueError(f"{directory} is not a controller checkpoint ({manifest.get('format')!r})")
    tensors = load_file(str(directory / WEIGHTS))
    policy = FlowMatchingPolicy(PolicyConfig.from_json(manifest["policy"]))
    policy.load_state_dict(
        {k.removeprefix("policy."): v for k, v in tensors.items() if k.startswith("policy.")}
    )
    policy.eval()
    return LoadedPolicy(
        policy,
        ActionNormalizer.from_tensors(tensors),
        FeatureSpec.from_json(manifest["features"]),
        manifest,
    )
