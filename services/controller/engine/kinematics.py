"""The end effector's position from the joints (forward kinematics on the task's robot
model), for demonstrations, which record joints but not the gripper's position, and for
openpi clients that send joints only. Live simulator observations carry it (`eef_pos`).

The robot and its base are the same in every config of a task, so one model per task
serves every episode.
"""

from __future__ import annotations

import threading
from functools import cache

import numpy as np

import sim.core  # noqa: F401  (sim sets MUJOCO_GL, which mujoco reads when first imported)


class ForwardKinematics:
    def __init__(self, task_name: str) -> None:
        import mujoco  # here, not at the top: `sim` (imported above) must pick the GL backend

        from sim.core.tasks import load_task

        task = load_task(task_name)
        self.model = task.model(task.default_config())
        self.data = mujoco.MjData(self.model)
        self._kinematics = mujoco.mj_kinematics
        self.binding = task.binding(self.model)
        self._lock = threading.Lock()  # one MjData: callers on several threads take turns

    def eef(self, qpos: np.ndarray) -> np.ndarray:
        """(..., 7) joint positions -> (..., 3) end-effector positions (m)."""
        q = np.asarray(qpos, dtype=np.float64)
        flat = q.reshape(-1, q.shape[-1])
        out = np.empty((len(flat), 3), dtype=np.float32)
        with self._lock:
            for i, row in enumerate(flat):
                self.data.qpos[self.binding.qpos_adr[: len(row)]] = row
                self._kinematics(self.model, self.data)
                out[i] = self.data.site_xpos[self.binding.eef_site]
        return out.reshape(*q.shape[:-1], 3)


@cache
def forward_kinematics(task_name: str) -> ForwardKinematics:
    return ForwardKinematics(task_name)
