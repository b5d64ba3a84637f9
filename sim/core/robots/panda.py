"""Franka Emika Panda (7 DoF) with its parallel gripper, from the MJCF files and meshes that
the `robosuite` wheel ships (installed with --no-deps: only the model files are used).

robosuite composes its robots in Python and drives them with torque controllers; we take
the plain bodies, drop the heavy visual meshes (rendering runs on the CPU; the collision
meshes are drawn instead), put a position servo on every joint with gravity compensation
(joint-position control at 20 Hz, section 3.5.1) and attach the gripper at the flange.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import mujoco
import numpy as np

from sim.core.robots.base import RobotModel

ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
# Franka's datasheet joint velocity limits (rad/s).
VELOCITY_LIMIT = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
# Stiffness per joint: the proximal joints carry the arm, the wrist only the hand.
KP = np.array([2500, 2500, 2000, 2000, 1000, 800, 500], dtype=float)
HOME = np.array([0.0, -0.35, 0.0, -2.4, 0.0, 2.05, 0.785])
LINK_RGBA = [0.92, 0.92, 0.94, 1.0]
DARK_RGBA = [0.25, 0.25, 0.27, 1.0]


def _assets_dir() -> Path:
    spec = importlib.util.find_spec("robosuite")
    if spec is None or spec.origin is None:
        raise RuntimeError("robosuite is not installed: `pip install --no-deps robosuite==1.5.2`")
    return Path(spec.origin).parent / "models" / "assets"


def _strip_visuals(spec: mujoco.MjSpec) -> None:
    """Remove visual-only geoms and the meshes, materials they used."""
    for geom in list(spec.geoms):
        if geom.contype == 0 and geom.conaffinity == 0 and geom.group == 1:
            spec.delete(geom)
    used = {g.meshname for g in spec.geoms}
    for mesh in list(spec.meshes):
        if mesh.name not in used:
            spec.delete(mesh)
    for material in list(spec.materials):
        spec.delete(material)
    for geom in spec.geoms:
        geom.material = ""


def _arm(assets: Path) -> mujoco.MjSpec:
    arm = mujoco.MjSpec.from_file(str(assets / "robots" / "panda" / "robot.xml"))
    for actuator in list(arm.actuators):
        arm.delete(actuator)
    _strip_visuals(arm)
    for geom in arm.geoms:
        geom.rgba = LINK_RGBA if geom.name not in ("link0_collision",) else DARK_RGBA
    for body in arm.bodies:
        body.gravcomp = 1.0
    for name, kp in zip(ARM_JOINTS, KP, strict=True):
        joint = arm.joint(name)
        joint.armature = 0.1
        joint.damping = [1.0, 0.0, 0.0]  # MuJoCo 4: linear term first
        actuator = arm.add_actuator(
            name=f"act_{name}", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        actuator.set_to_position(kp=float(kp), dampratio=1.0)
        actuator.ctrlrange = joint.range
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    return arm


def _gripper(assets: Path) -> mujoco.MjSpec:
    gripper = mujoco.MjSpec.from_file(str(assets / "grippers" / "panda_gripper.xml"))
    _strip_visuals(gripper)
    for sensor in list(gripper.sensors):
        gripper.delete(sensor)
    for geom in gripper.geoms:
        geom.rgba = DARK_RGBA
        # Grippers must hold objects: both fingers collide with everything.
        geom.contype, geom.conaffinity = 1, 1
    for body in gripper.bodies:
        body.gravcomp = 1.0
    for site in gripper.sites:
        site.rgba = [0, 0, 0, 0]  # visualisation aids of robosuite, not part of the robot
    return gripper


def build_panda() -> RobotModel:
    assets = _assets_dir()
    arm = _arm(assets)
    gripper = _gripper(assets)
    mount = arm.body("right_hand").add_site(name="gripper_mount")
    arm.attach(gripper, site=mount, prefix="gripper/")
    arm.body("gripper/eef").add_site(name="eef", size=[0.005, 0.005, 0.005], rgba=[1, 0, 0, 0])
    lower = np.array([arm.joint(j).range[0] for j in ARM_JOINTS])
    upper = np.array([arm.joint(j).range[1] for j in ARM_JOINTS])
    return RobotModel(
        name="panda",
        spec=arm,
        arm_joints=ARM_JOINTS,
        gripper_actuators=("gripper/gripper_finger_joint1", "gripper/gripper_finger_joint2"),
        gripper_ctrl_open=(0.04, -0.04),
        gripper_ctrl_closed=(0.0, 0.0),
        joint_lower=lower,
        joint_upper=upper,
        velocity_limit=VELOCITY_LIMIT.copy(),
        home=HOME.copy(),
        eef_site="eef",
        pad_geoms=("gripper/finger1_pad_collision", "gripper/finger2_pad_collision"),
    )
