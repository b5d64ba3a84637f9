"""MASK's action library (section 4.3.5): 13 motions x 7 waist yaws = 91 joint trajectories,
and the in-between that carries the robot from where it stands into the next one.

"For the robots to face the user in the correct direction, we gave variants in the yaw
direction at the waist": theta_w = -pi/3 + pi i / 9, i = 0..6, added to the waist yaw of
every frame of a motion (whose own waist yaw stays 0). At run time the robot takes the
variant nearest the heading of the person it interacts with (`yaw_index_for`).

`ActionLibrary.plan(current_q, motion, yaw_index)` is what a behaviour player streams: the
in-between from `current_q` (limit-aware, `trajectory.in_between`) followed by the motion,
at 20 Hz, every row inside the joint limits and every step under the velocity limits.
"""

from __future__ import annotations

from collections.abc import Iterator
from functools import cache

import numpy as np

from shared.models.persona import MOTIONS, WAIST_YAWS, nearest_yaw
from sim.core.persona.motions import KEYFRAMES
from sim.core.persona.robot import WAIST_YAW, PersonaRobot, build_persona_robot
from sim.core.persona.trajectory import in_between, sample_keyframes

YAWS = WAIST_YAWS
yaw_index_for = nearest_yaw  # the contract's one rule, by the library's name


class UnknownMotion(KeyError):
    """No motion of that name in the library."""


class ActionLibrary:
    """The 91 trajectories of one persona robot, built once (`library()` caches them)."""

    def __init__(self, robot: PersonaRobot) -> None:
        self.robot = robot
        self.base = {name: sample_keyframes(KEYFRAMES[name]()) for name in MOTIONS}
        self._check_known()

    def _check_known(self) -> None:
        missing = set(MOTIONS) - set(self.base)
        if missing:
            raise ValueError(f"motions without keyframes: {sorted(missing)}")

    def trajectory(self, motion: str, yaw_index: int) -> np.ndarray:
        """(T, D) joint positions of `motion` turned to yaw variant `yaw_index` (0..6)."""
        if motion not in self.base:
            raise UnknownMotion(f"unknown motion {motion!r}; known: {', '.join(MOTIONS)}")
        if not 0 <= yaw_index < len(YAWS):
            raise IndexError(f"yaw index {yaw_index} is not in 0..{len(YAWS) - 1}")
        turned = self.base[motion].copy()
        turned[:, WAIST_YAW] += YAWS[yaw_index]
        return turned

    def trajectories(self) -> Iterator[tuple[str, int, np.ndarray]]:
        """Every (motion, yaw index, trajectory): the 91 of the library."""
        for motion in MOTIONS:
            for index in range(len(YAWS)):
                yield motion, index, self.trajectory(motion, index)

    def plan(self, current_q: np.ndarray, motion: str, yaw_index: int) -> np.ndarray:
        """(N + T, D): the in-between from `current_q` (clipped into the joint limits), then
        the motion; N is the fewest ticks that keep every joint under its velocity limit."""
        target = self.trajectory(motion, yaw_index)
        start = np.clip(
            np.asarray(current_q, dtype=np.float64), self.robot.joint_lower, self.robot.joint_upper
        )
        bridge = in_between(start, target[0], self.robot.velocity_limit)
        return np.concatenate([bridge, target])

    def actions(self, current_q: np.ndarray, motion: str, yaw_index: int, face: int) -> np.ndarray:
        """`plan` with the face index appended to every row: actions for the stage."""
        joints = self.plan(current_q, motion, yaw_index)
        return np.column_stack([joints, np.full(len(joints), float(face))])


@cache
def library() -> ActionLibrary:
    """The action library of the persona robot (built once per process)."""
    return ActionLibrary(build_persona_robot())
