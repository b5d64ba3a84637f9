"""What every robot model provides to tasks and to the action stream.

An action is the robot's joint position targets, then one more component, its `channel`:
the gripper command of a manipulator, the face shown on the persona robot's screen. The
joint part is clamped and rate-limited alike for every robot (`sim.core.physics.control`);
what the channel means is the robot's.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class ActionChannel:
    """The last action component: its name and range, and how fast it may change."""

    name: str
    low: float
    high: float
    velocity_limit: float | None = None  # units per second; None: not rate-limited


GRIPPER = ActionChannel("gripper", 0.0, 1.0)


@dataclass(frozen=True, kw_only=True)
class JointRobot:
    """A robot driven by joint position targets and one channel."""

    name: str
    spec: mujoco.MjSpec  # the robot, actuators on every driven joint, no scene
    arm_joints: tuple[str, ...]  # the joints the action drives, in action order
    joint_lower: np.ndarray
    joint_upper: np.ndarray
    velocity_limit: np.ndarray  # rad/s per driven joint
    home: np.ndarray  # joint positions at reset
    eef_site: str  # the point observed as `eef_pos`
    channel: ActionChannel = GRIPPER

    @property
    def action_dim(self) -> int:
        """Joint positions, then the channel."""
        return len(self.arm_joints) + 1

    @property
    def action_names(self) -> list[str]:
        return [*self.arm_joints, self.channel.name]

    @property
    def action_lower(self) -> np.ndarray:
        return np.append(self.joint_lower, self.channel.low)

    @property
    def action_upper(self) -> np.ndarray:
        return np.append(self.joint_upper, self.channel.high)

    @property
    def action_velocity_limit(self) -> np.ndarray:
        """Per joint, then the channel's when it has one (as the stream's metadata says)."""
        if self.channel.velocity_limit is None:
            return self.velocity_limit.copy()
        return np.append(self.velocity_limit, self.channel.velocity_limit)


@dataclass(frozen=True, kw_only=True)
class RobotModel(JointRobot):
    """A manipulator: an arm and a gripper driven by the channel in [0 open, 1 closed]."""

    gripper_actuators: tuple[str, ...]  # driven together by the last action component
    gripper_ctrl_closed: tuple[float, ...]
    gripper_ctrl_open: tuple[float, ...]
    pad_geoms: tuple[str, ...]  # fingertip geoms, for grasp detection
