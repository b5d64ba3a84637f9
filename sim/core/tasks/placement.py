"""Seeded, non-overlapping initial placements of free bodies on the table."""

from __future__ import annotations

import mujoco
import numpy as np


def set_free_body(
    model: mujoco.MjModel, data: mujoco.MjData, body: str, xyz: np.ndarray, yaw: float = 0.0
) -> None:
    joint = model.body(body).jntadr[0]
    adr = model.jnt_qposadr[joint]
    data.qpos[adr : adr + 3] = xyz
    data.qpos[adr + 3 : adr + 7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]


def scatter(
    rng: np.random.Generator,
    count: int,
    x_range: tuple[float, float],
    y_range: tuple[float, float],
    min_gap: float,
    avoid: list[np.ndarray] | None = None,
    tries: int = 2000,
) -> list[np.ndarray]:
    """`count` xy points in the box, each at least `min_gap` from the others and `avoid`."""
    placed: list[np.ndarray] = []
    others = list(avoid or [])
    for _ in range(tries):
        if len(placed) == count:
            return placed
        p = np.array([rng.uniform(*x_range), rng.uniform(*y_range)])
        if all(np.linalg.norm(p - q) >= min_gap for q in placed + others):
            placed.append(p)
    raise RuntimeError(f"could not place {count} objects {min_gap} m apart")
