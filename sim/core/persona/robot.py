"""The persona robot: the Fourier GR1's upper body (waist, head, two arms) from the MJCF the
`robosuite` wheel ships, standing fixed on its (frozen) legs, with a face screen on its head.

Section 4.3.5's robot expresses a persona by motions and by emojis on its screen. We keep
the GR1's kinematic tree, joint ranges and inertias and drop the rest: the free joint and
the leg joints (the base is fixed, so the legs only stand), the torque motors, and the
visual meshes (420k triangles: a frame took 180 ms on the CPU renderer; primitives sized to
the links take 20 ms). Every link gets a capsule or box that also serves self-collision
checks, and every driven joint a position servo with gravity compensation (joint-position
control at 20 Hz, as the arm tasks). The action's last component is the face index.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from shared.conventions import CONTROL_HZ
from shared.models.persona import FACES
from sim.core.persona.face_screen import add_face_screens
from sim.core.robots.base import ActionChannel, JointRobot

WAIST = ("torso_waist_yaw", "torso_waist_pitch", "torso_waist_roll")
HEAD = ("head_yaw", "head_roll", "head_pitch")
ARM = (
    "shoulder_pitch",
    "shoulder_roll",
    "shoulder_yaw",
    "elbow_pitch",
    "wrist_yaw",
    "wrist_roll",
    "wrist_pitch",
)
JOINTS = WAIST + HEAD + tuple(f"r_{j}" for j in ARM) + tuple(f"l_{j}" for j in ARM)
WAIST_YAW = 0  # index of the waist yaw joint, which the yaw variants turn
# rad/s: a turn of the upper body is slow, the head and the hands quick enough to wave.
VELOCITY = {"torso": (1.5, 1.0, 1.0), "head": (2.0, 1.5, 1.5)}
ARM_VELOCITY = (3.5, 3.5, 3.5, 3.5, 4.5, 4.5, 4.5)
ARM_KP = (120.0, 120.0, 60.0, 80.0, 15.0, 15.0, 15.0)
FACE = ActionChannel("face", 0.0, float(len(FACES) - 1), (len(FACES) - 1) * CONTROL_HZ)

WHITE = [0.93, 0.93, 0.95, 1.0]
GREY = [0.55, 0.57, 0.62, 1.0]
DARK = [0.16, 0.17, 0.2, 1.0]
ACCENT = [0.2, 0.45, 0.85, 1.0]


@dataclass(frozen=True, kw_only=True)
class PersonaRobot(JointRobot):
    """The GR1 upper body; `face_geoms` are the screens, one per face, in `FACES` order."""

    face_geoms: tuple[str, ...]
    collision_geoms: tuple[str, ...]


def _gr1_xml() -> Path:
    spec = importlib.util.find_spec("robosuite")
    if spec is None or spec.origin is None:
        raise RuntimeError("robosuite is not installed: `pip install --no-deps robosuite==1.5.2`")
    return Path(spec.origin).parent / "models" / "assets" / "robots" / "gr1" / "robot.xml"


def _strip(spec: mujoco.MjSpec) -> None:
    """Everything but the bodies, their inertias and the upper body's joints."""
    for kind in (spec.actuators, spec.geoms, spec.cameras, spec.sites, spec.meshes):
        for element in list(kind):
            spec.delete(element)
    for element in list(spec.materials) + list(spec.textures) + list(spec.excludes):
        spec.delete(element)
    for joint in list(spec.joints):
        if joint.name not in JOINTS:
            spec.delete(joint)  # the free joint and the legs: the robot stands fixed


# (body, geom type, size, pos or fromto, rgba, collides): primitives sized to the GR1's links.
CAPSULE, BOX, SPHERE, CYLINDER = (
    mujoco.mjtGeom.mjGEOM_CAPSULE,
    mujoco.mjtGeom.mjGEOM_BOX,
    mujoco.mjtGeom.mjGEOM_SPHERE,
    mujoco.mjtGeom.mjGEOM_CYLINDER,
)
Shape = tuple[str, str, mujoco.mjtGeom, list[float], list[float], list[float], bool]
TORSO: list[Shape] = [
    ("pelvis", "whole_body", CAPSULE, [0.075], [0, -0.08, -0.05, 0, 0.08, -0.05], DARK, True),
    ("waist", "torso_waist_yaw", CYLINDER, [0.06, 0.03], [0, 0, 0.03], GREY, False),
    ("abdomen", "torso_waist_pitch", CYLINDER, [0.07, 0.045], [0, 0, 0.045], WHITE, False),
    ("chest", "torso_waist_roll", BOX, [0.085, 0.11, 0.12], [-0.01, 0, 0.16], WHITE, True),
    ("chest_band", "torso_waist_roll", BOX, [0.087, 0.112, 0.015], [-0.01, 0, 0.09], ACCENT, False),
    ("neck", "head_yaw", CAPSULE, [0.028], [0, 0, -0.04, 0, 0, 0.02], GREY, False),
    ("head", "head_pitch", BOX, [0.075, 0.085, 0.075], [0, 0, 0.055], DARK, True),
    ("ear_r", "head_pitch", CYLINDER, [0.025, 0.01], [0, -0.093, 0.055], ACCENT, False),
    ("ear_l", "head_pitch", CYLINDER, [0.025, 0.01], [0, 0.093, 0.055], ACCENT, False),
]
LEGS: list[Shape] = [
    (f"{s}_{name}", f"{s}_{body}", kind, size, where, rgba, False)
    for s in ("l", "r")
    for name, body, kind, size, where, rgba in (
        ("hip", "thigh_roll", SPHERE, [0.065], [0.0, 0.0, 0.0], GREY),
        ("thigh", "thigh_pitch", CAPSULE, [0.06], [0.0, 0.0, -0.03, 0.0, 0.0, -0.33], WHITE),
        ("shank", "shank_pitch", CAPSULE, [0.05], [0.0, 0.0, -0.02, 0.0, 0.0, -0.31], WHITE),
        ("foot", "foot_roll", BOX, [0.11, 0.05, 0.025], [0.04, 0.0, -0.05], DARK),
    )
]


def _arm(side: str) -> list[Shape]:
    return [
        (f"{side}_shoulder", f"{side}_upper_arm_roll", SPHERE, [0.045], [0, 0, 0], GREY, False),
        (
            f"{side}_upper_arm",
            f"{side}_upper_arm_yaw",
            CAPSULE,
            [0.038],
            [0, 0, -0.03, 0, 0, -0.15],
            WHITE,
            True,
        ),
        (f"{side}_elbow", f"{side}_lower_arm_pitch", SPHERE, [0.036], [0, 0, 0], GREY, False),
        (
            f"{side}_forearm",
            f"{side}_hand_yaw",
            CAPSULE,
            [0.033],
            [0, 0, -0.01, 0, 0, -0.17],
            WHITE,
            True,
        ),
        (f"{side}_hand", f"{side}_hand_pitch", BOX, [0.04, 0.018, 0.05], [0, 0, -0.06], DARK, True),
    ]


SHAPES = TORSO + LEGS + _arm("r") + _arm("l")
# Links two joints apart along an arm overlap at the joint between them: never a collision.
EXCLUDES = [
    (f"{s}_{a}", f"{s}_{b}")
    for s in ("r", "l")
    for a, b in (("upper_arm_yaw", "hand_yaw"), ("hand_yaw", "hand_pitch"))
]


def _add_shapes(spec: mujoco.MjSpec) -> tuple[str, ...]:
    colliding = []
    for name, body, kind, size, where, rgba, collides in SHAPES:
        geom = spec.body(body).add_geom(name=name, type=kind, rgba=rgba, density=0.0)
        geom.size[: len(size)] = size
        if len(where) == 6:
            geom.fromto = where
        else:
            geom.pos = where
        geom.contype, geom.conaffinity = (1, 1) if collides else (0, 0)
        geom.group = 1
        if collides:
            colliding.append(name)
    for a, b in EXCLUDES:
        spec.add_exclude(bodyname1=a, bodyname2=b)
    return tuple(colliding)


def _servos(spec: mujoco.MjSpec) -> None:
    kp = [300.0, 300.0, 300.0, 30.0, 30.0, 30.0, *ARM_KP, *ARM_KP]
    for body in spec.bodies:
        body.gravcomp = 1.0
    for name, gain in zip(JOINTS, kp, strict=True):
        joint = spec.joint(name)
        joint.armature = 0.05
        joint.damping = [0.5, 0.0, 0.0]  # MuJoCo 4: linear term first
        actuator = spec.add_actuator(
            name=f"act_{name}", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        actuator.set_to_position(kp=gain, dampratio=1.0)
        actuator.ctrlrange = joint.range
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE


def build_persona_robot() -> PersonaRobot:
    spec = mujoco.MjSpec.from_file(str(_gr1_xml()))
    _strip(spec)
    colliding = _add_shapes(spec)
    _servos(spec)
    face_geoms = add_face_screens(spec, spec.body("head_pitch"), x=0.076, z=0.055)
    spec.body("head_pitch").add_site(name="face", pos=[0.08, 0, 0.055], rgba=[0, 0, 0, 0])
    lower = np.array([spec.joint(j).range[0] for j in JOINTS])
    upper = np.array([spec.joint(j).range[1] for j in JOINTS])
    velocity = np.array([*VELOCITY["torso"], *VELOCITY["head"], *ARM_VELOCITY, *ARM_VELOCITY])
    return PersonaRobot(
        name="gr1_persona",
        spec=spec,
        arm_joints=JOINTS,
        joint_lower=lower,
        joint_upper=upper,
        velocity_limit=velocity,
        home=np.zeros(len(JOINTS)),
        eef_site="face",
        channel=FACE,
        face_geoms=face_geoms,
        collision_geoms=colliding,
    )
