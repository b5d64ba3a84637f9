"""The persona robot: its model, joints and limits, and the face screen (12 emojis, one
shown per frame)."""

import itertools

import mujoco
import numpy as np
import pytest

from shared.models.persona import FACES
from sim.core.persona.face_screen import HIDDEN, show_face
from sim.core.persona.faces import draw_face
from sim.core.persona.library_check import SelfCollision
from sim.core.persona.robot import JOINTS, build_persona_robot
from sim.core.robots import load_robot
from sim.core.tasks import load_task


def test_the_model_builds_with_a_fixed_base_and_servos_on_waist_head_and_arms() -> None:
    robot = load_robot("gr1_persona")
    model = robot.spec.copy().compile()
    assert model.nq == model.nv == model.nu == len(JOINTS) == 20
    kinds = {int(model.jnt_type[j]) for j in range(model.njnt)}
    assert kinds == {int(mujoco.mjtJoint.mjJNT_HINGE)}  # no free joint, no legs
    assert {model.joint(j).name for j in range(model.njnt)} == set(JOINTS)
    assert model.nmesh == 0  # primitives only: cheap to render
    assert robot.action_dim == 21 and robot.action_names[-1] == "face"


def test_joint_limits_are_arrays_from_the_gr1_ranges() -> None:
    robot = build_persona_robot()
    assert robot.joint_lower.shape == robot.joint_upper.shape == (20,)
    assert np.all(robot.joint_lower < robot.joint_upper)
    assert robot.joint_lower[0] == pytest.approx(-1.05)  # waist yaw
    assert robot.velocity_limit.shape == (20,) and np.all(robot.velocity_limit > 0)
    assert robot.action_lower[-1] == 0 and robot.action_upper[-1] == len(FACES) - 1
    # The face may switch from any expression to any other in one 20 Hz tick.
    assert robot.action_velocity_limit[-1] == pytest.approx(11 * 20)
    assert np.all(robot.joint_lower <= robot.home) and np.all(robot.home <= robot.joint_upper)


def test_home_has_no_self_contact() -> None:
    robot = build_persona_robot()
    assert SelfCollision(robot).contacts(robot.home) == []


def test_the_twelve_faces_are_drawn_and_differ_from_one_another() -> None:
    images = {face: draw_face(face).astype(float) for face in FACES}
    assert all(img.shape == (96, 128, 3) for img in images.values())
    for a, b in itertools.combinations(FACES, 2):
        assert np.abs(images[a] - images[b]).mean() > 2.0, (a, b)


def _scene_screens(task_face: int) -> list[np.ndarray]:
    task = load_task("persona_stage")
    state = task.reset(0)
    model, data = state.model, state.data
    scene = mujoco.MjvScene(model, maxgeom=2000)
    camera = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, camera)
    mujoco.mjv_updateScene(
        model, data, mujoco.MjvOption(), None, camera, mujoco.mjtCatBit.mjCAT_ALL, scene
    )
    screens = task.binding(model).screens
    show_face(scene, screens, task_face)
    by_geom = {scene.geoms[i].objid: scene.geoms[i] for i in range(scene.ngeom)}
    return [np.array(by_geom[g].pos) for g in screens]


@pytest.mark.parametrize("face", range(len(FACES)))
def test_every_face_geom_can_be_the_one_shown(face: int) -> None:
    positions = _scene_screens(face)
    shown = [i for i, pos in enumerate(positions) if not np.allclose(pos, HIDDEN)]
    assert shown == [face]
    assert positions[face][2] > 1.3  # on the head, 1.4 m up
