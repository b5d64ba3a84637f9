"""Run one planned demonstration and record it as a plain, msgpack-able dict: every tick
(action, joint state, gripper, object poses), the subgoal edges the operator went through,
and the scene graph at every keyframe (the start of each edge, and the final state)."""

from __future__ import annotations

import asyncio
from typing import Any

import numpy as np

from sim.demos.plans import DemoPlan
from sim.demos.scripts import run_script
from sim.rendering import RenderingUnavailable, process_renderer
from sim.scene_graph import build_scene_graph
from sim.tasks import load_task
from sim.tasks.base import ManipulationTask, State


def keyframe(task: ManipulationTask, state: State, edge: str | None, boxes: str) -> dict[str, Any]:
    segmentation = None
    if boxes == "segmentation":
        try:
            segmentation = asyncio.run(process_renderer().segmentation(state, "scene", 320, 240))
        except RenderingUnavailable:
            segmentation = None  # the graph then says box_source=projection
    graph = build_scene_graph(task, state, segmentation=segmentation)
    return {"tick": state.tick, "edge": edge, "graph": graph.to_json(), "text": graph.to_text()}


def record_episode(plan: DemoPlan, boxes: str = "segmentation") -> dict[str, Any]:
    task = load_task(plan.task)
    config = task.config(plan.config)
    state = task.reset(plan.seed, config)
    objects = task.objects(config)
    actions: list[np.ndarray] = []
    qpos: list[np.ndarray] = []
    targets: list[np.ndarray] = []
    opening: list[float] = []
    poses: list[np.ndarray] = []
    keyframes: list[dict[str, Any]] = []

    def on_tick(before: State, action: np.ndarray, after: State) -> None:
        obs = task.observe(before)
        actions.append(np.asarray(action, dtype=np.float32))
        qpos.append(obs["qpos"].astype(np.float32))
        targets.append(before.arm_target.astype(np.float32))
        opening.append(float(obs["gripper_opening"]))
        poses.append(np.stack([obs["objects"][o] for o in objects]).astype(np.float32))

    def on_keyframe(now: State, label: str) -> None:
        keyframes.append(keyframe(task, now, label, boxes))

    rng = np.random.default_rng(plan.seed + 7919)
    op = run_script(task, state, plan.path, rng, plan.style(), on_tick, on_keyframe)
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
        "action": np.stack(actions),
        "qpos": np.stack(qpos),
        "arm_target": np.stack(targets),  # tracked before each tick (after the limiter)
        "gripper_opening": np.asarray(opening, dtype=np.float32),
        "object_poses": np.stack(poses),
        "subgoals": [
            {"label": s.label, "start": s.start, "end": e}
            for s, e in zip(op.subgoals, ends, strict=True)
        ],
        "keyframes": keyframes,
    }
