"""Run one planned demonstration and record it as a plain, msgpack-able dict: every tick
(action, joint state, gripper, object poses), the subgoal edges the operator went through,
and the scene graph at every keyframe (the start of each edge, and the final state)."""

from __future__ import annotations

import asyncio
from typing import Any

import numpy as np

from pipelines.vine_data.plans import DemoPlan
from shared.conventions import OBSERVED_BEFORE_ACTION
from sim.core.rendering import RenderingUnavailable, process_renderer
from sim.core.scene_graph import build_scene_graph
from sim.core.scripted.scripts import run_script
from sim.core.tasks import load_task
from sim.core.tasks.base import ManipulationTask, State


def keyframe(task: ManipulationTask, state: State, edge: str | None, boxes: str) -> dict[str, Any]:
    segmentation = None
    if boxes == "segmentation":
        try:
            segmentation = asyncio.run(process_renderer().segmentation(state, "scene", 320, 240))
        except RenderingUnavailable:
            segmentation = None  # the graph then says box_source=projection
    graph = build_scene_graph(task, state, segmentation=segmentation)
    return {"tick": state.tick, "edge": edge, "graph": graph.to_json(), "text": graph.to_text()}


class TickRecorder:
    """The `on_tick` hook that records every executed tick: the operator's action, and the
    observation it was chosen on (the one before it: the first is `start`'s, each later
    one the state the previous tick left)."""

    def __init__(self, task: ManipulationTask, objects: list[str], start: State) -> None:
        self.task = task
        self.objects = objects
        self.actions: list[np.ndarray] = []
        self.qpos: list[np.ndarray] = []
        self.targets: list[np.ndarray] = []
        self.opening: list[float] = []
        self.poses: list[np.ndarray] = []
        self._now = task.observe(start)  # read now: `start`'s data is stepped in place

    def __call__(self, before: State, action: np.ndarray, after: State) -> None:
        obs = self._now
        self.actions.append(np.asarray(action, dtype=np.float32))
        self.qpos.append(obs["qpos"].astype(np.float32))
        self.targets.append(before.arm_target.astype(np.float32))  # a field, not stepped
        self.opening.append(float(obs["gripper_opening"]))
        self.poses.append(np.stack([obs["objects"][o] for o in self.objects]).astype(np.float32))
        self._now = self.task.observe(after)

    def __len__(self) -> int:
        return len(self.actions)

    def arrays(self) -> dict[str, Any]:
        return {
            "action": np.stack(self.actions),
            "qpos": np.stack(self.qpos),
            "arm_target": np.stack(self.targets),  # tracked before each tick (after the limiter)
            "gripper_opening": np.asarray(self.opening, dtype=np.float32),
            "object_poses": np.stack(self.poses),
            "observed": OBSERVED_BEFORE_ACTION,
        }


def record_episode(plan: DemoPlan, boxes: str = "segmentation") -> dict[str, Any]:
    task = load_task(plan.task)
    config = task.config(plan.config)
    state = task.reset(plan.seed, config)
    objects = task.objects(config)
    recorder = TickRecorder(task, objects, state)
    keyframes: list[dict[str, Any]] = []

    def on_keyframe(now: State, label: str) -> None:
        keyframes.append(keyframe(task, now, label, boxes))

    rng = np.random.default_rng(plan.seed + 7919)
    op = run_script(task, state, plan.path, rng, plan.style(), recorder, on_keyframe)
    final = op.state
    keyframes.append(keyframe(task, final, None, boxes))
    ends = [s.start for s in op.subgoals[1:]] + [final.tick]
    return {
        "index": plan.index,
        "task": plan.task,
        "config": plan.config,
        "split": config.split,
        "instruction": config.instruction,
        "path": list(plan.path),
        "seed": plan.seed,
        "operator": plan.operator,
        "sigma": plan.style().position_sigma,
        "action_noise": plan.style().action_noise,
        "outcome": {
            "status": final.outcome.status,
            "reason": final.outcome.reason,
            "tick": final.tick,
        },
        "objects": objects,
        **recorder.arrays(),
        "subgoals": [
            {"label": s.label, "start": s.start, "end": e}
            for s, e in zip(op.subgoals, ends, strict=True)
        ],
        "keyframes": keyframes,
    }
