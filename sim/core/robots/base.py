"""What every robot model provides to tasks and to the action stream."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class RobotModel:
    name: str
    spec: mujoco.MjSpec  # the arm with its gripper, actuators on every joint, no scene
    arm_joints: tuple[str, ...]
    gripper_actuators: tuple[str, ...]  # driven together by the last action component
    gripper_ctrl_closed: tuple[float, ...]
    gripper_ctrl_open: tuple[float, ...]
    joint_lower: np.ndarray
    joint_upper: np.ndarray
    velocity_limit: np.ndarray  # rad/s per arm joint
    home: np.ndarray  # arm joint positions at reset
    eef_site: str  # the point between the fingertips
    pad_geoms: tuple[str, ...]  # fingertip geoms, for grasp detection

    @property
    def action_dim(self) -> int:
        """Arm joint positions, then one gripper command in [0 (open), 1 (closed)]."""
        return len(self.arm_joints) + 1

    @property
    def action_names(self) -> list[str]:
        return [*self.arm_joints, "gripper"]

    @property
    def action_lower(self) -> np.ndarray:
        return np.append(self.joint_lower, 0.0)

    @property
    def action_upper(self) -> np.ndarray:
        return np.append(self.joint_upper, 1.0)
