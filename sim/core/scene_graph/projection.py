"""Pinhole projection of world points into a MuJoCo camera's image."""

from __future__ import annotations

import mujoco
import numpy as np


def project(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    camera: str,
    width: int,
    height: int,
    points: np.ndarray,
) -> np.ndarray:
    """(N, 3) world points -> (N, 2) pixel coordinates (u right, v down)."""
    cam = model.camera(camera).id
    pos = data.cam_xpos[cam]
    rot = data.cam_xmat[cam].reshape(3, 3)  # columns: camera x, y, z axes in world
    local = (np.atleast_2d(points) - pos) @ rot
    # MuJoCo cameras look along -z with y up.
    depth = np.maximum(-local[:, 2], 1e-6)
    focal = 0.5 * height / np.tan(np.deg2rad(model.cam_fovy[cam]) / 2)
    u = width / 2 + focal * local[:, 0] / depth
    v = height / 2 - focal * local[:, 1] / depth
    return np.stack([u, v], axis=1)
