"""Manipulation skills of the scripted teleoperator, shared by every task's scripts: each is
one or two subgoal edges (grasp x / insert x in y / place x at y, App. B.0.2)."""

from __future__ import annotations

import numpy as np

from sim.core.scripted.teleop import Teleoperator

CARRY_Z = 0.2


def pick_up(op: Teleoperator, body: str, grasp_height: float) -> bool:
    """Open above the body, descend to `grasp_height` above its origin, close, lift. Taking
    over a grasp that already holds the body (a policy's, not yet called done), the
    operator only finishes the lift: opening there would drop it."""
    p = op.pose(body)
    if op.grip_cmd >= 0.5 and op.task.grasped(op.state, body):
        return op.move([p[0], p[1], CARRY_Z], ticks=25)
    return (
        op.grip(False, ticks=4)
        and op.move([p[0], p[1], p[2] + grasp_height + 0.1], ticks=30)
        and op.move([p[0], p[1], p[2] + grasp_height], ticks=20)
        and op.grip(True)
        and op.move([p[0], p[1], CARRY_Z], ticks=25)
    )


def lower_into(
    op: Teleoperator, body: str, xy: np.ndarray, floor_z: float, clearance: float = 0.002
) -> bool:
    """Carry the held body over `xy`, lower its origin to `floor_z`, release, retreat.

    The hold offset is measured after the grasp (an operator sees how the plug sits in the
    fingers); the aim is noisy in xy like a human's.
    """
    offset = op.eef() - op.pose(body)
    above = [xy[0] + offset[0], xy[1] + offset[1], floor_z + offset[2] + 0.1]
    if not op.move(above, ticks=35, aim_noise=True):
        return False
    current = op.eef()
    down = [current[0], current[1], floor_z + offset[2] + clearance]
    return (
        op.move(down, ticks=30)
        and op.grip(False)
        and op.move([current[0], current[1], CARRY_Z], ticks=20)
    )


# A held body this close to its spot (xy, m) and below the approach height is already being
# set down: an operator taking over finishes that instead of lifting it to start again.
SETTING_DOWN_XY = 0.02


def place_at(op: Teleoperator, body: str, xy: np.ndarray, origin_z: float) -> bool:
    """Carry the held body over `xy`, lower it until its origin is at `origin_z`, release.
    Taking over a placement already under way (a policy's: the body held near its spot,
    lowered part of the way), the operator lowers it the rest of the way from there; lifting
    it back up first would teach a policy to undo its own progress."""
    pose = op.pose(body)
    offset = op.eef() - pose
    above = [xy[0] + offset[0], xy[1] + offset[1], origin_z + offset[2] + 0.1]
    setting_down = (
        op.grip_cmd >= 0.5
        and op.task.grasped(op.state, body)
        and np.linalg.norm(pose[:2] - np.asarray(xy)[:2]) <= SETTING_DOWN_XY
        and op.eef()[2] < above[2]
    )
    if not setting_down and not op.move(above, ticks=35, aim_noise=True):
        return False
    here = op.eef()
    return (
        op.move([here[0], here[1], origin_z + offset[2] + 0.004], ticks=25)
        and op.grip(False)
        and op.move([here[0], here[1], CARRY_Z], ticks=20)
    )


def push(op: Teleoperator, start: np.ndarray, end: np.ndarray) -> bool:
    """Closed gripper from `start` to `end` (both 3D), approached from above."""
    return (
        op.grip(True, ticks=6)
        and op.move([start[0], start[1], CARRY_Z], ticks=25)
        and op.move(start, ticks=20)
        and op.move(end, ticks=35)
        and op.move([end[0], end[1], CARRY_Z], ticks=20)
    )
