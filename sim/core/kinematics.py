"""Inverse kinematics of the arm's end-effector site by damped least squares on MuJoCo's
site Jacobian, solved on a scratch MjData so the simulation itself is never touched.

Used by the scripted teleoperator to turn Cartesian waypoints (gripper pointing down, a
yaw about the vertical) into joint-position targets.
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim.core.tasks.base import RobotBinding


def down_orientation(yaw: float) -> np.ndarray:
    """Rotation matrix of a gripper pointing straight down, turned by `yaw` about z."""
    c, s = np.cos(yaw), np.sin(yaw)
    # x axis along the yaw direction, z axis down: columns are the site's axes in world.
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


class ArmIK:
    def __init__(self, model: mujoco.MjModel, binding: RobotBinding) -> None:
        self.model = model
        self.binding = binding
        self.scratch = mujoco.MjData(model)
        self.lower = binding.robot.joint_lower
        self.upper = binding.robot.joint_upper
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))

    def solve(
        self,
        q_start: np.ndarray,
        position: np.ndarray,
        rotation: np.ndarray,
        iterations: int = 60,
        damping: float = 1e-3,
        tolerance: float = 1e-4,
    ) -> tuple[np.ndarray, float]:
        """Joint positions reaching the pose, and the remaining position error (m)."""
        d = self.scratch
        b = self.binding
        q = np.clip(q_start.copy(), self.lower, self.upper)
        error_norm = np.inf
        for _ in range(iterations):
            d.qpos[b.qpos_adr] = q
            mujoco.mj_kinematics(self.model, d)
            mujoco.mj_comPos(self.model, d)
            site_pos = d.site_xpos[b.eef_site]
            site_rot = d.site_xmat[b.eef_site].reshape(3, 3)
            pos_err = position - site_pos
            rot_err_mat = rotation @ site_rot.T
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, rot_err_mat.ravel())
            rot_err = np.zeros(3)
            mujoco.mju_quat2Vel(rot_err, quat, 1.0)
            error = np.concatenate([pos_err, 0.5 * rot_err])
            error_norm = float(np.linalg.norm(pos_err))
            if error_norm < tolerance and np.linalg.norm(rot_err) < 1e-3:
                break
            mujoco.mj_jacSite(self.model, d, self._jacp, self._jacr, b.eef_site)
            jac = np.vstack([self._jacp[:, b.qvel_adr], 0.5 * self._jacr[:, b.qvel_adr]])
            dq = jac.T @ np.linalg.solve(jac @ jac.T + damping * np.eye(6), error)
            q = np.clip(q + dq, self.lower, self.upper)
        return q, error_norm
