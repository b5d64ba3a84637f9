"""A `RobotLink` on a task stepped in this process: the same physics as the simulator
service, without the network. The closed-loop evaluation runs on it (hundreds of episodes
on 2 cores); the service's executions run over the simulator's WebSocket instead."""

from __future__ import annotations

import asyncio

import numpy as np

from services.controller.engine.executor import LinkObservation
from services.controller.engine.features import RobotState
from sim.core.rendering import RenderingUnavailable, process_renderer
from sim.core.scene_graph import build_scene_graph
from sim.core.tasks.base import ManipulationTask, State


class LocalLink:
    def __init__(self, task: ManipulationTask, state: State, boxes: str = "projection") -> None:
        self.task = task
        self.state = state
        self.boxes = boxes

    def _observation(self) -> LinkObservation:
        obs = self.task.observe(self.state)
        state = RobotState(
            qpos=obs["qpos"].astype(np.float32),
            gripper=float(obs["gripper"]),
            opening=float(obs["gripper_opening"]),
            objects=[pose.astype(np.float32) for pose in obs["objects"].values()],
            arm_target=self.state.arm_target.astype(np.float32),
            eef=obs["eef_pos"].astype(np.float32),
        )
        outcome = self.state.outcome
        return LinkObservation(state, self.state.tick, outcome.status, outcome.reason)

    async def observe(self) -> LinkObservation:
        return self._observation()

    def scene_text(self, boxes: str | None = None) -> str:
        """The scene graph now, outside an event loop (segmentation boxes render)."""
        return asyncio.run(self.scene(boxes))

    async def scene(self, boxes: str | None = None) -> str:
        segmentation = None
        if (boxes or self.boxes) == "segmentation":
            try:
                segmentation = await process_renderer().segmentation(self.state, "scene", 320, 240)
            except RenderingUnavailable:
                segmentation = None
        return build_scene_graph(self.task, self.state, segmentation=segmentation).to_text()

    async def act(self, actions: np.ndarray) -> LinkObservation:
        for action in np.asarray(actions, dtype=np.float64):
            if self.state.outcome.done:
                break
            self.state = self.task.step(self.state, action)
        return self._observation()

    async def hold(self) -> None:
        self.state = self.task.hold(self.state)
