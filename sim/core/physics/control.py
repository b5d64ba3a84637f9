"""Joint-position control at 20 Hz over a 2 ms physics step (25 substeps per tick), with the
robot's limits enforced before anything is simulated (section 3.5.1).

An action is the robot's joint targets and its channel (a manipulator's gripper command in
[0, 1], the persona robot's face index). Non-finite values are
refused (`ActionError`); finite values outside the joint range are clamped to it, and a
target that moves a joint faster than its velocity limit allows in one tick is moved only
as far as the limit allows. Both are reported back (`clamped`, `rate_limited`) so a client
knows its command was not executed verbatim.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.conventions import CONTROL_HZ
from sim.core.robots.base import JointRobot

PHYSICS_TIMESTEP = 0.002
SUBSTEPS = round(1.0 / (CONTROL_HZ * PHYSICS_TIMESTEP))


class ActionError(ValueError):
    """The action cannot be executed; the message says why (dimension, non-finite...)."""


@dataclass(frozen=True)
class LimitedAction:
    arm_target: np.ndarray
    channel: float  # the last component, clamped to its range
    clamped: bool
    rate_limited: bool


class ActionLimiter:
    def __init__(self, robot: JointRobot) -> None:
        self.robot = robot
        self.lower = robot.action_lower
        self.upper = robot.action_upper
        self.max_step = robot.velocity_limit / CONTROL_HZ

    def check_shape(self, actions: np.ndarray) -> np.ndarray:
        """(D,) or (H, D) -> (H, D) float64; refuses a wrong dimension or non-finite values."""
        array = np.asarray(actions, dtype=np.float64)
        if array.ndim == 1:
            array = array[None, :]
        if array.ndim != 2 or array.shape[1] != self.robot.action_dim:
            raise ActionError(
                f"action must have shape ({self.robot.action_dim},) or "
                f"(H, {self.robot.action_dim}); got {tuple(np.shape(actions))}"
            )
        if array.shape[0] == 0:
            raise ActionError("action chunk is empty")
        if not np.isfinite(array).all():
            raise ActionError("action contains NaN or infinite values")
        return array

    def limit(self, action: np.ndarray, previous_target: np.ndarray) -> LimitedAction:
        clipped = np.clip(action, self.lower, self.upper)
        clamped = bool(np.any(clipped != action))
        arm = clipped[:-1]
        step = np.clip(arm - previous_target, -self.max_step, self.max_step)
        rate_limited = bool(np.any(np.abs(arm - previous_target) > self.max_step + 1e-12))
        return LimitedAction(previous_target + step, float(clipped[-1]), clamped, rate_limited)
