"""A standing person as COCO-17 keypoints in the robot frame (metres; x forward from the
robot, y left, z up), from where they stand, where they face and what their hands do."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# COCO-17 order: nose, eyes (l, r), ears (l, r), shoulders, elbows, wrists, hips, knees, ankles.
NOSE, L_EYE, R_EYE, L_EAR, R_EAR = 0, 1, 2, 3, 4
L_SHOULDER, R_SHOULDER, L_ELBOW, R_ELBOW, L_WRIST, R_WRIST = 5, 6, 7, 8, 9, 10
L_HIP, R_HIP, L_KNEE, R_KNEE, L_ANKLE, R_ANKLE = 11, 12, 13, 14, 15, 16
JOINTS = 17


@dataclass(frozen=True)
class Pose:
    x: float
    y: float
    facing_rad: float  # the direction the person faces, in the robot frame
    left_hand_up: bool = False
    right_hand_up: bool = False
    left_swing: float = 0.0  # sideways offset of a wrist (m): waving moves it
    right_swing: float = 0.0
    height: float = 1.7


def keypoints(pose: Pose) -> np.ndarray:
    forward = np.array([math.cos(pose.facing_rad), math.sin(pose.facing_rad), 0.0])
    left = np.array([-forward[1], forward[0], 0.0])
    base = np.array([pose.x, pose.y, 0.0])
    up = np.array([0.0, 0.0, 1.0])
    h = pose.height
    points = np.zeros((JOINTS, 3))

    def at(ahead: float, side: float, z: float) -> np.ndarray:
        return base + ahead * forward + side * left + z * up

    points[NOSE] = at(0.10, 0.0, 0.94 * h)
    points[L_EYE], points[R_EYE] = at(0.08, 0.03, 0.965 * h), at(0.08, -0.03, 0.965 * h)
    points[L_EAR], points[R_EAR] = at(0.0, 0.08, 0.95 * h), at(0.0, -0.08, 0.95 * h)
    points[L_SHOULDER], points[R_SHOULDER] = at(0, 0.2, 0.82 * h), at(0, -0.2, 0.82 * h)
    for side, elbow, wrist, raised, swing in (
        (1, L_ELBOW, L_WRIST, pose.left_hand_up, pose.left_swing),
        (-1, R_ELBOW, R_WRIST, pose.right_hand_up, pose.right_swing),
    ):
        if raised:
            points[elbow] = at(0.05, side * 0.3, 0.9 * h)
            points[wrist] = at(0.05, side * 0.3 + swing, 1.05 * h)
        else:
            points[elbow] = at(0.0, side * 0.25, 0.62 * h)
            points[wrist] = at(0.05, side * 0.25 + swing, 0.45 * h)
    points[L_HIP], points[R_HIP] = at(0, 0.12, 0.52 * h), at(0, -0.12, 0.52 * h)
    points[L_KNEE], points[R_KNEE] = at(0, 0.12, 0.28 * h), at(0, -0.12, 0.28 * h)
    points[L_ANKLE], points[R_ANKLE] = at(0, 0.12, 0.04 * h), at(0, -0.12, 0.04 * h)
    return points


def facing_robot(x: float, y: float) -> float:
    return math.atan2(-y, -x)
