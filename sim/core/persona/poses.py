"""Joint-space poses of the persona robot, written in words a choreographer uses.

A pose is a full joint vector in the robot's action order (`robot.JOINTS`). Arms are given
per side in side-free terms: `raise_` swings the arm forward and up (shoulder pitch,
negative on the GR1), `out` lifts it sideways away from the body (shoulder roll, whose sign
differs per side), `twist` turns the forearm towards the body (shoulder yaw), `bend` folds
the elbow (negative). The GR1's joints mirror so, a left arm is a right arm's values with
roll, yaw, wrist yaw and wrist roll negated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.core.persona.robot import JOINTS

INDEX = {name: i for i, name in enumerate(JOINTS)}


@dataclass(frozen=True)
class Arm:
    raise_: float = 0.0  # forward and up (rad)
    out: float = 0.1  # sideways, away from the body
    twist: float = 0.0  # forearm towards the body
    bend: float = 0.3  # elbow fold
    wrist_twist: float = 0.0
    wrist_roll: float = 0.0
    wrist_pitch: float = 0.0

    def values(self, side: str) -> dict[str, float]:
        mirror = 1.0 if side == "r" else -1.0
        return {
            f"{side}_shoulder_pitch": -self.raise_,
            f"{side}_shoulder_roll": -mirror * self.out,
            f"{side}_shoulder_yaw": mirror * self.twist,
            f"{side}_elbow_pitch": -self.bend,
            f"{side}_wrist_yaw": mirror * self.wrist_twist,
            f"{side}_wrist_roll": mirror * self.wrist_roll,
            f"{side}_wrist_pitch": self.wrist_pitch,
        }


REST_ARM = Arm()


def pose(
    right: Arm = REST_ARM,
    left: Arm | None = None,
    *,
    lean: float = 0.0,  # waist pitch, forward
    tilt: float = 0.0,  # waist roll, towards the robot's right
    look: float = 0.0,  # head yaw, to the robot's left
    nod: float = 0.0,  # head pitch, down
    head_tilt: float = 0.0,  # head roll
) -> np.ndarray:
    """A full joint vector; `left` mirrors `right` when omitted. The waist yaw stays 0: the
    action library's yaw variants turn it."""
    q = np.zeros(len(JOINTS))
    values = {
        "torso_waist_pitch": lean,
        "torso_waist_roll": tilt,
        "head_yaw": look,
        "head_pitch": nod,
        "head_roll": head_tilt,
        **right.values("r"),
        **(left or right).values("l"),
    }
    for name, value in values.items():
        q[INDEX[name]] = value
    return q


REST = pose()
