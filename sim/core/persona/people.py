"""Kinematic people in front of the persona robot, posed from COCO-17 keypoints.

Section 4.3.3's perception reads people as COCO-17 keypoints in the robot frame (metres; x
forward from the robot, y left, z up from the floor; `sim.core.people.skeleton`). The
stage shows up to four of them: each person is a set of mocap bodies (a head sphere, a
torso box, capsules for the upper and lower arms and legs) placed between the keypoints
they join. Mocap poses live in MjData, so each session shows its own people and a
checkpoint keeps them. A slot with no person is moved out of sight.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from sim.core.people import skeleton as k

MAX_PEOPLE = 4
HIDDEN_Z = -50.0
SHIRTS = ([0.85, 0.3, 0.25, 1], [0.25, 0.55, 0.85, 1], [0.3, 0.7, 0.35, 1], [0.8, 0.6, 0.2, 1])
SKIN = [0.87, 0.72, 0.6, 1]
TROUSERS = [0.22, 0.24, 0.3, 1]
# Limb capsules: (name, from keypoint, to keypoint, radius, half-length, colour: shirt or not).
LIMBS = (
    ("upper_arm_l", k.L_SHOULDER, k.L_ELBOW, 0.04, 0.13, True),
    ("upper_arm_r", k.R_SHOULDER, k.R_ELBOW, 0.04, 0.13, True),
    ("forearm_l", k.L_ELBOW, k.L_WRIST, 0.035, 0.12, False),
    ("forearm_r", k.R_ELBOW, k.R_WRIST, 0.035, 0.12, False),
    ("thigh_l", k.L_HIP, k.L_KNEE, 0.06, 0.19, False),
    ("thigh_r", k.R_HIP, k.R_KNEE, 0.06, 0.19, False),
    ("shin_l", k.L_KNEE, k.L_ANKLE, 0.05, 0.19, False),
    ("shin_r", k.R_KNEE, k.R_ANKLE, 0.05, 0.19, False),
)
PARTS = ("head", "torso", *(name for name, *_ in LIMBS))


def body_name(slot: int, part: str) -> str:
    return f"person_{slot}_{part}"


def _part(spec: mujoco.MjSpec, slot: int, part: str) -> mujoco.MjsBody:
    return spec.worldbody.add_body(name=body_name(slot, part), mocap=True, pos=[0, 0, HIDDEN_Z])


def add_people(spec: mujoco.MjSpec, count: int = MAX_PEOPLE) -> None:
    """Add `count` hidden people (mocap bodies, no collisions) to the scene."""
    common: dict[str, Any] = {"contype": 0, "conaffinity": 0, "group": 1, "density": 0.0}
    for slot in range(count):
        shirt = SHIRTS[slot % len(SHIRTS)]
        _part(spec, slot, "head").add_geom(
            type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.11, 0, 0], rgba=SKIN, **common
        )
        _part(spec, slot, "torso").add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.19, 0.27], rgba=shirt, **common
        )
        for name, _, _, radius, half, on_shirt in LIMBS:
            colour = shirt if on_shirt else SKIN if name.startswith("fore") else TROUSERS
            _part(spec, slot, name).add_geom(
                type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[radius, half, 0], rgba=colour, **common
            )


def _quat_z_to(direction: np.ndarray) -> np.ndarray:
    """The rotation taking +z onto `direction` (w, x, y, z)."""
    quat = np.zeros(4)
    norm = float(np.linalg.norm(direction))
    if norm < 1e-9:
        return np.array([1.0, 0.0, 0.0, 0.0])
    mujoco.mju_quatZ2Vec(quat, direction / norm)
    return quat


def _frame_quat(up: np.ndarray, left: np.ndarray) -> np.ndarray:
    """The rotation whose z axis is `up` and whose y axis is `left`, made orthonormal."""
    z = up / max(float(np.linalg.norm(up)), 1e-9)
    y = left - z * float(left @ z)
    y = y / max(float(np.linalg.norm(y)), 1e-9)
    x = np.cross(y, z)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.stack([x, y, z], axis=1).ravel())
    return quat


class PeopleBinding:
    """The mocap ids of every person's parts in a compiled model."""

    def __init__(self, model: mujoco.MjModel, count: int = MAX_PEOPLE) -> None:
        self.count = count
        self.mocap = {
            (slot, part): int(model.body_mocapid[model.body(body_name(slot, part)).id])
            for slot in range(count)
            for part in PARTS
        }

    def hide(self, data: mujoco.MjData, slot: int) -> None:
        for part in PARTS:
            data.mocap_pos[self.mocap[slot, part]] = [0.0, 0.0, HIDDEN_Z]
            data.mocap_quat[self.mocap[slot, part]] = [1.0, 0.0, 0.0, 0.0]

    def place(self, data: mujoco.MjData, slot: int, keypoints: np.ndarray) -> None:
        """Pose the person in `slot` from its (17, 3) COCO-17 keypoints (robot frame)."""
        p = np.asarray(keypoints, dtype=np.float64)
        head = p[[k.NOSE, k.L_EAR, k.R_EAR]].mean(axis=0)
        shoulders = (p[k.L_SHOULDER] + p[k.R_SHOULDER]) / 2
        hips = (p[k.L_HIP] + p[k.R_HIP]) / 2
        self._set(
            data, slot, "head", head + np.array([0.0, 0.0, 0.01]), np.array([1.0, 0.0, 0.0, 0.0])
        )
        left = (p[k.L_SHOULDER] - p[k.R_SHOULDER]) + (p[k.L_HIP] - p[k.R_HIP])
        torso = _frame_quat(shoulders - hips, left)
        self._set(data, slot, "torso", (shoulders + hips) / 2, torso)
        for name, a, b, *_ in LIMBS:
            self._set(data, slot, name, (p[a] + p[b]) / 2, _quat_z_to(p[b] - p[a]))

    def show(self, data: mujoco.MjData, people: Mapping[int, np.ndarray]) -> None:
        """Place people by slot (slot -> keypoints); hide every slot not given."""
        for slot in range(self.count):
            if slot in people:
                self.place(data, slot, people[slot])
            else:
                self.hide(data, slot)

    def _set(
        self, data: mujoco.MjData, slot: int, part: str, pos: np.ndarray, quat: np.ndarray
    ) -> None:
        data.mocap_pos[self.mocap[slot, part]] = pos
        data.mocap_quat[self.mocap[slot, part]] = quat


def assign_slots(previous: Mapping[str, int], tracks: list[str]) -> dict[str, int]:
    """Track id -> slot: a track keeps its slot (and shirt) while it stays; a new one takes
    the lowest free slot."""
    slots = {t: previous[t] for t in tracks if t in previous}
    free = [s for s in range(MAX_PEOPLE) if s not in slots.values()]
    for track in tracks:
        if track not in slots:
            slots[track] = free.pop(0)
    return slots
