"""Records every executed tick of a session's episode: the action sent, the joint state,
the gripper, every object's pose and the outcome. Downloaded as msgpack-numpy (arrays) or
JSON; it is the raw material of a demonstration."""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.core.tasks.task import State, Task


class EpisodeRecorder:
    def __init__(self, task: Task, state: State) -> None:
        self.task = task
        self.objects = task.objects(state.config)
        self.meta = {
            "task": task.name,
            "config": state.config.name,
            "instruction": state.config.instruction,
            "seed": state.seed,
            "action_names": task.robot.action_names,
            "objects": self.objects,
        }
        self.actions: list[np.ndarray] = []
        self.qpos: list[np.ndarray] = []
        self.gripper: list[float] = []
        self.poses: list[np.ndarray] = []
        self.status: list[str] = []
        self.stored = 0  # ticks already written to the store (SessionStore.append_ticks)

    def record(self, action: np.ndarray, state: State) -> None:
        obs = self.task.observe(state)
        self.actions.append(np.asarray(action, dtype=np.float32))
        self.qpos.append(obs["qpos"].astype(np.float32))
        self.gripper.append(float(obs["gripper_opening"]))
        self.poses.append(np.stack([obs["objects"][o] for o in self.objects]).astype(np.float32))
        self.status.append(state.outcome.status)

    def __len__(self) -> int:
        return len(self.actions)

    def rows(self, start: int = 0) -> list[dict[str, Any]]:
        """Ticks from `start` on as JSON rows, for the store (the log outlives the process)."""
        return [
            {
                "action": self.actions[i].tolist(),
                "qpos": self.qpos[i].tolist(),
                "gripper": self.gripper[i],
                "poses": self.poses[i].tolist(),
                "status": self.status[i],
            }
            for i in range(start, len(self))
        ]

    def load_rows(self, rows: list[dict[str, Any]]) -> None:
        """The stored ticks of a session restored after a restart, before it records more."""
        for row in rows:
            self.actions.append(np.asarray(row["action"], dtype=np.float32))
            self.qpos.append(np.asarray(row["qpos"], dtype=np.float32))
            self.gripper.append(float(row["gripper"]))
            self.poses.append(np.asarray(row["poses"], dtype=np.float32))
            self.status.append(str(row["status"]))
        self.stored = len(self)

    def export(self, final: State) -> dict[str, Any]:
        n, dim, k = len(self), self.task.robot.action_dim, len(self.objects)
        return {
            **self.meta,
            "ticks": n,
            "outcome": {"status": final.outcome.status, "reason": final.outcome.reason},
            "action": np.stack(self.actions) if n else np.zeros((0, dim), np.float32),
            "qpos": np.stack(self.qpos) if n else np.zeros((0, dim - 1), np.float32),
            "gripper_opening": np.asarray(self.gripper, dtype=np.float32),
            "object_poses": np.stack(self.poses) if n else np.zeros((0, k, 7), np.float32),
            "status": list(self.status),
        }
