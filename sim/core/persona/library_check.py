"""The action library's build-time check (section 4.3.5's "collision handling process for
every motion"): each of the 91 trajectories inside the joint limits, every step under the
velocity limits, and no self-contact (arm, torso, head, pelvis, legs) at any frame.

Contacts are found by MuJoCo itself: each frame's joint positions are set on a model of the
robot alone and `mj_forward` runs the collision pipeline over the robot's collision geoms.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from shared.conventions import CONTROL_HZ
from sim.core.persona.action_library import ActionLibrary
from sim.core.persona.robot import PersonaRobot


@dataclass(frozen=True)
class Problem:
    motion: str
    yaw_index: int
    frame: int
    what: str

    def __str__(self) -> str:
        return f"{self.motion} (yaw {self.yaw_index}) frame {self.frame}: {self.what}"


class SelfCollision:
    """Self-contacts of the persona robot at given joint positions (a robot-only model)."""

    def __init__(self, robot: PersonaRobot) -> None:
        spec = robot.spec.copy()
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.qpos_adr = np.array(
            [self.model.jnt_qposadr[self.model.joint(j).id] for j in robot.arm_joints]
        )

    def contacts(self, q: np.ndarray) -> list[tuple[str, str]]:
        self.data.qpos[self.qpos_adr] = q
        mujoco.mj_forward(self.model, self.data)
        pairs = self.data.contact.geom[: self.data.ncon]
        return [(self.model.geom(a).name, self.model.geom(b).name) for a, b in pairs]


def check_trajectory(
    robot: PersonaRobot, collision: SelfCollision, trajectory: np.ndarray
) -> list[tuple[int, str]]:
    """(frame, what) for every frame outside the limits, too fast, or in self-contact."""
    found: list[tuple[int, str]] = []
    eps = 1e-9
    outside = (trajectory < robot.joint_lower - eps) | (trajectory > robot.joint_upper + eps)
    for frame in np.flatnonzero(outside.any(axis=1)):
        joints = [robot.arm_joints[j] for j in np.flatnonzero(outside[frame])]
        found.append((int(frame), f"outside the limits of {', '.join(joints)}"))
    speed = np.abs(np.diff(trajectory, axis=0)) * CONTROL_HZ
    too_fast = speed > robot.velocity_limit + eps
    for frame in np.flatnonzero(too_fast.any(axis=1)):
        joints = [robot.arm_joints[j] for j in np.flatnonzero(too_fast[frame])]
        found.append((int(frame) + 1, f"faster than the limits of {', '.join(joints)}"))
    for index, q in enumerate(trajectory):
        touching = collision.contacts(q)
        if touching:
            found.append((index, "self-contact " + ", ".join(f"{a}-{b}" for a, b in touching)))
    return found


def check_library(library: ActionLibrary) -> list[Problem]:
    """Every problem of the 91 trajectories; empty when the library is sound."""
    collision = SelfCollision(library.robot)
    return [
        Problem(motion, index, frame, what)
        for motion, index, trajectory in library.trajectories()
        for frame, what in check_trajectory(library.robot, collision, trajectory)
    ]
