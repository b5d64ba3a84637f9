"""The five cues of one person from 3D keypoints (section 4.3.3), and Eq. 4.4's curiosity.

- raised hands: the wrists above the nose (0, 1, 2);
- distance: the nose's distance from the robot on the floor plane, close below t_d;
- gaze: g, the cosine between the normal of the nose-eyes plane (out of the face) and the
  direction from the nose to the robot's head; gaze above t_g;
- hand motion: a wrist's mean speed relative to the nose over a short window above t_v
  (hands carried along by walking do not wave; a wave's turning points do not flicker);
- approach: the nose's speed towards the robot over the last L_v seconds, approaching or
  leaving past t_a, static between.
"""

from __future__ import annotations

import math

import numpy as np

from services.persona.engine.keypoint_layouts import KeypointLayout

Point = np.ndarray  # (3,) metres, robot frame


def floor_distance(point: Point) -> float:
    return float(math.hypot(point[0], point[1]))


def raised_hands(keypoints: np.ndarray, layout: KeypointLayout) -> int:
    nose_z = keypoints[layout.nose, 2]
    wrists = (keypoints[layout.left_wrist, 2], keypoints[layout.right_wrist, 2])
    return sum(1 for z in wrists if z > nose_z)


def gaze_cosine(keypoints: np.ndarray, layout: KeypointLayout, robot_head: Point) -> float:
    """g(p): how squarely the face points at the robot, in [-1, 1]. The normal of the plane
    through the nose and both eyes, (left eye - nose) x (right eye - nose), points out of
    the face for a person upright; 0 where the plane is degenerate."""
    nose = keypoints[layout.nose]
    normal = np.cross(keypoints[layout.left_eye] - nose, keypoints[layout.right_eye] - nose)
    to_robot = robot_head - nose
    scale = float(np.linalg.norm(normal) * np.linalg.norm(to_robot))
    return float(normal @ to_robot / scale) if scale > 1e-12 else 0.0


def speed(a: Point, b: Point, dt: float) -> float:
    return float(np.linalg.norm(b - a) / dt) if dt > 0 else 0.0


def mean_speeds(track: list[tuple[float, Point, Point]]) -> tuple[float, float]:
    """Each wrist's path length over the track's time span (m/s), left and right."""
    if len(track) < 2 or track[-1][0] <= track[0][0]:
        return 0.0, 0.0
    span = track[-1][0] - track[0][0]
    lefts = np.array([p for _, p, _ in track])
    rights = np.array([p for _, _, p in track])

    def path(points: np.ndarray) -> float:
        return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())

    return path(lefts) / span, path(rights) / span


def approach_speed(track: list[tuple[float, Point]], window_s: float) -> float:
    """The nose's speed towards the robot (m/s, positive approaching) between the oldest
    position of the last `window_s` seconds and the newest."""
    if len(track) < 2:
        return 0.0
    t_new, newest = track[-1]
    oldest = next(((t, p) for t, p in track if t_new - t <= window_s), track[-1])
    dt = t_new - oldest[0]
    if dt <= 0:
        return 0.0
    return (floor_distance(oldest[1]) - floor_distance(newest)) / dt


def habituation(seen_s: float, time_constant_s: float) -> float:
    """Theta(t): a person seen only briefly counts less, 0 at first sight towards 1."""
    return 1.0 - math.exp(-max(0.0, seen_s) / time_constant_s)
