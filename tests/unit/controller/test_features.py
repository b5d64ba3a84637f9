"""What System 1 reads from texts and observations."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from services.controller.engine.features import (
    FINE_CM,
    Condition,
    FeatureSpec,
    RobotState,
    encode_condition,
    encode_state,
)
from services.controller.engine.subgoal_text import hashed_words
from shared.scene_text import node_centers, read_subgoal
from tests.support.timing import deadline_s

SCENE = """gripper open at (130, 10)
small charger at (107, 112) box [101 105 113 119]
strip socket 0 at (186, 113)
small charger inside dock"""


def test_edges_parse_into_a_verb_and_arguments() -> None:
    assert read_subgoal("insert(small charger, strip socket 0)").args == (
        "small charger",
        "strip socket 0",
    )
    assert read_subgoal("grasp(Small Charger)").verb == "grasp"
    assert read_subgoal("wave").args == ()


def test_node_centres_are_read_by_name_and_by_name_without_state() -> None:
    centers = node_centers(SCENE)
    assert centers["small charger"] == (107, 112)
    assert centers["gripper"] == (130, 10) and centers["gripper open"] == (130, 10)
    assert "small charger inside dock" not in centers


def test_hashed_words_are_deterministic_and_normalised() -> None:
    a = hashed_words("grasp(small charger)", 64)
    assert np.allclose(a, hashed_words("grasp(small charger)", 64))
    assert np.isclose(np.linalg.norm(a), 1.0)
    assert not np.allclose(a, hashed_words("grasp(round charger)", 64))
    assert not hashed_words("", 8).any()


def _state(objects: int) -> RobotState:
    return RobotState(
        qpos=np.arange(7, dtype=np.float32),
        gripper=1.0,
        opening=0.02,
        objects=[np.full(7, i, dtype=np.float32) for i in range(objects)],
        arm_target=np.arange(7, dtype=np.float32) + 0.5,
        eef=np.array([0.4, 0.0, 0.3], dtype=np.float32),
    )


def test_state_carries_joints_gripper_and_present_objects() -> None:
    spec = FeatureSpec(fine_offsets=False)
    out = encode_state(spec, _state(2))
    assert out.shape == (spec.state_dim,)
    assert np.allclose(out[:7], np.arange(7)) and out[7] == 1.0
    assert _state(2).target[0] == 0.5  # chunks are decoded against the tracked targets
    flags = out[10 + 7 : 10 + 24 : 8]
    assert flags.tolist() == [1.0, 1.0, 0.0]
    # the end effector, then each object's offset from it in cm (absent objects: zeros)
    relative = out[10 + 24 : -12]
    assert np.allclose(relative[:3], [0.4, 0.0, 0.3])
    eef = np.array([0.4, 0.0, 0.3])
    assert np.allclose(relative[3:6], (0.0 - eef) * 100.0, atol=1e-3)  # object 0 at the origin
    assert np.allclose(relative[6:9], (1.0 - eef) * 100.0, atol=1e-3)
    assert not relative[9:].any()


def test_the_edge_progress_is_seen_up_to_the_specs_cap() -> None:
    spec = FeatureSpec()
    capped = replace(spec, progress_cap=24)
    at = spec.progress_index
    for ticks, plain, seen in (
        (10, 0.1, 0.1),
        (24, 0.24, 0.24),
        (100, 1.0, 0.24),
        (900, 4.0, 0.24),
    ):
        state = replace(_state(2), edge_ticks=ticks)
        assert encode_state(spec, state)[at] == pytest.approx(plain)
        assert encode_state(capped, state)[at] == pytest.approx(seen)
    old = {k: v for k, v in spec.to_json().items() if k != "progress_cap"}
    assert FeatureSpec.from_json(old).progress_cap == 400  # as checkpoints were trained


def test_an_eef_relative_policy_refuses_a_state_without_the_end_effector() -> None:
    state = RobotState(np.zeros(7, np.float32), 0.0, 0.0, [])
    with pytest.raises(ValueError, match="end-effector"):
        encode_state(FeatureSpec(), state)
    assert encode_state(FeatureSpec(eef_relative=False), state).shape == (34,)


def test_checkpoints_from_before_eef_features_load_without_them() -> None:
    old = {k: v for k, v in FeatureSpec().to_json().items() if k != "eef_relative"}
    assert FeatureSpec.from_json(old).eef_relative is False


def test_forward_kinematics_matches_the_simulator() -> None:
    from services.controller.engine.kinematics import forward_kinematics
    from sim.core.tasks import load_task

    task = load_task("plug_insertion")
    state = task.reset(3, task.config("strip3-flap-away-left"))
    obs = task.observe(state)
    fk = forward_kinematics("plug_insertion")
    assert np.allclose(fk.eef(obs["qpos"]), obs["eef_pos"], atol=1e-5)
    rows = fk.eef(np.stack([obs["qpos"]] * 2))
    assert rows.shape == (2, 3)


def test_the_flat_baseline_sees_the_instruction_only() -> None:
    condition = Condition("plug it", "grasp(small charger)", SCENE, SCENE)
    subgoal = encode_condition(FeatureSpec(), condition)
    flat = encode_condition(FeatureSpec(conditioning="instruction"), condition)
    assert subgoal.shape == flat.shape
    assert np.allclose(subgoal[:32], flat[:32]) and not flat[32:].any() and subgoal[32:].any()
    # the edge's argument is located in the scene
    assert np.allclose(subgoal[96:99], [107 / 320, 112 / 240, 1.0])


def test_the_flat_baseline_sees_the_instruction_and_the_names_in_its_scene() -> None:
    moved = SCENE.replace("(107, 112)", "(120, 98)").replace("(186, 113)", "(190, 101)")
    spec = FeatureSpec(conditioning="scene", scene_points=6)
    here = encode_condition(spec, Condition("plug it", node=SCENE))
    there = encode_condition(spec, Condition("plug it", node=moved))
    blind = encode_condition(FeatureSpec(conditioning="instruction"), Condition("plug it"))
    assert np.allclose(here, there)  # places are state features, not words
    assert np.allclose(here[:32], blind[:32]) and not here[96:].any()
    names = " ".join(sorted(node_centers(SCENE)))
    assert np.allclose(here[32:96], hashed_words(names, 64)) and here[32:96].any()


def test_scene_points_are_offsets_from_the_gripper() -> None:
    with pytest.raises(ValueError, match="eef_relative"):
        FeatureSpec(conditioning="scene", scene_points=2, eef_relative=False)


def test_the_scene_block_holds_each_fixtures_offset_flag_and_fine_copy() -> None:
    base, spec = FeatureSpec(), FeatureSpec(conditioning="scene", scene_points=2)
    assert spec.state_dim == base.state_dim + 2 * 7 + 3 * 3
    eef = np.array([0.4, 0.0, 0.3])
    socket = (eef + np.array([0.004, 0.3, -0.01])).astype(np.float32)
    state = replace(_state(2), scene_points=(socket, None))
    out = encode_state(spec, state)
    assert np.allclose(out[: base.state_dim], encode_state(base, state))
    block = out[base.state_dim :]
    assert np.allclose(block[:3], [0.4, 30.0, -1.0], atol=1e-3) and block[3] == 1.0
    assert np.allclose(block[4:7], [0.4, FINE_CM, -1.0], atol=1e-3)
    assert not block[7:14].any()  # the empty slot
    objects = block[14:].reshape(3, 3)
    for i, pose in enumerate(state.objects):
        expected = np.clip((np.asarray(pose[:3]) - eef) * 100.0, -FINE_CM, FINE_CM)
        assert np.allclose(objects[i], expected, atol=1e-3)
    assert not objects[2].any()  # no third object


def test_a_scenes_fixtures_are_its_places_that_are_not_objects_in_name_order() -> None:
    from services.controller.engine.camera import fixture_names, scene_geometry
    from sim.core.scene_graph import build_scene_graph
    from sim.core.tasks import load_task
    from sim.core.tasks.plug_insertion.task import strip_block

    task = load_task("plug_insertion")
    for config, sockets in (("strip3-flap-away-left", 3), ("strip2-right", 2)):
        state = task.reset(5, task.config(config))
        scene = build_scene_graph(task, state).to_text()
        poses = list(task.observe(state)["objects"].values())
        names = fixture_names(scene, poses, task.name)
        assert names == ["dock", *[f"strip socket {i}" for i in range(sockets)]]
        points = scene_geometry(task.name, scene, poses, 6).scene_points
        assert len(points) == 6 and all(p is None for p in points[len(names) :])
        for i in range(sockets):  # through z = 0, as the edges' points
            located = points[1 + i]
            assert located is not None
            assert np.linalg.norm(located[:2] - strip_block(state.config).socket_xy(i)) < 0.08


def test_unknown_conditioning_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown conditioning"):
        FeatureSpec(conditioning="vision")


def test_an_edges_argument_is_matched_to_its_object_through_the_scene_camera() -> None:
    from services.controller.engine.camera import edge_geometry

    def argument_object(task: str, edge: str, scene: str, poses: list) -> int | None:
        return edge_geometry(task, edge, scene, "", poses).argument_object

    from sim.core.scene_graph import build_scene_graph
    from sim.core.tasks import load_task

    task = load_task("plug_insertion")
    for seed in (1, 2, 3):  # the chargers sit in shuffled dock slots
        state = task.reset(seed, task.config("strip3-flap-away-left"))
        scene = build_scene_graph(task, state).to_text()
        poses = list(task.observe(state)["objects"].values())
        for slot, body in enumerate(task.objects(state.config)):
            name = task.charger_name(state.config, body.removeprefix("charger_"))
            assert argument_object(task.name, f"grasp({name})", scene, poses) == slot
        assert argument_object(task.name, "grasp(teapot)", scene, poses) is None
        assert argument_object(task.name, "close", scene, poses) is None


def test_the_edges_geometry_is_a_feature_only_where_known() -> None:
    spec = FeatureSpec(fine_offsets=False)
    eef = np.array([0.4, 0.0, 0.3])
    socket = np.array([0.6, 0.1, 0.0], dtype=np.float32)
    matched = encode_state(spec, replace(_state(2), argument_object=1, second_point=socket))
    unmatched = encode_state(spec, _state(2))
    assert np.allclose(matched[-12:-9], (1.0 - eef) * 100.0, atol=1e-3) and matched[-9] == 1.0
    assert np.allclose(matched[-8:-5], (socket - eef) * 100.0, atol=1e-3) and matched[-5] == 1.0
    assert not matched[-4:].any()  # no goal point given
    assert not unmatched[-12:].any()


def test_the_edges_offsets_come_again_on_a_fine_clipped_scale() -> None:
    coarse, fine = FeatureSpec(fine_offsets=False), FeatureSpec()
    assert fine.state_dim == coarse.state_dim + 9
    eef = np.array([0.4, 0.0, 0.3])
    socket = (eef + np.array([0.003, -0.5, 0.01])).astype(np.float32)  # 3 mm, -50 cm, 1 cm away
    state = replace(_state(2), argument_object=0, second_point=socket)
    out = encode_state(fine, state)
    assert np.allclose(out[: coarse.state_dim], encode_state(coarse, state))
    argument, second, goal = out[-9:-6], out[-6:-3], out[-3:]
    assert np.allclose(argument, np.clip((0.0 - eef) * 100.0, -FINE_CM, FINE_CM), atol=1e-3)
    assert np.allclose(second, [0.3, -FINE_CM, 1.0], atol=1e-3)  # mm kept, far clipped
    assert not goal.any()  # absent: its flag (in the coarse part) says so


def test_checkpoints_from_before_fine_offsets_load_without_them() -> None:
    old = {k: v for k, v in FeatureSpec().to_json().items() if k != "fine_offsets"}
    assert FeatureSpec.from_json(old).fine_offsets is False


def test_backprojection_inverts_the_scene_cameras_projection() -> None:
    from services.controller.engine.camera import scene_camera

    camera = scene_camera("plug_insertion")
    for point in ([0.6, 0.075, 0.0], [0.42, -0.11, 0.0], [0.5, 0.2, 0.0]):
        uv = camera.project(np.asarray([point]))[0]
        assert np.allclose(camera.backproject((uv[0], uv[1])), point, atol=1e-4)


def test_a_sockets_text_centre_back_projects_to_within_its_slack() -> None:
    from services.controller.engine.camera import pixel_middle, scene_camera
    from shared.scene_text import node_centers
    from sim.core.scene_graph import build_scene_graph
    from sim.core.tasks import load_task
    from sim.core.tasks.plug_insertion.sockets import TOP_Z
    from sim.core.tasks.plug_insertion.task import strip_block

    task, camera = load_task("plug_insertion"), scene_camera("plug_insertion")
    middle, corner = [], []
    for config in task.configs().values():
        centers = node_centers(build_scene_graph(task, task.reset(0, config)).to_text())
        for i in range(config.params["sockets"]):
            true = strip_block(config).socket_xy(i)
            center = centers[f"strip socket {i}"]
            middle.append(np.abs(camera.backproject(pixel_middle(center), TOP_Z)[:2] - true))
            corner.append(np.abs(camera.backproject(center, TOP_Z)[:2] - true))
    # a prong has 3 mm of slack across the strip (x) and 4 mm along it
    assert np.max(middle, axis=0).tolist() <= [0.003, 0.004]
    assert np.max(corner, axis=0)[0] > 0.003  # the pixel's corner misses some sockets


def test_an_insertions_geometry_names_the_held_charger_and_the_socket() -> None:
    from services.controller.engine.camera import edge_geometry
    from sim.core.scene_graph import build_scene_graph
    from sim.core.tasks import load_task
    from sim.core.tasks.plug_insertion.task import strip_block

    task = load_task("plug_insertion")
    state = task.reset(4, task.config("strip3-flap-away-left"))
    scene = build_scene_graph(task, state).to_text()
    poses = list(task.observe(state)["objects"].values())
    name = task.charger_name(state.config, "round")
    geometry = edge_geometry(task.name, f"insert({name}, strip socket 1)", scene, "", poses)
    assert geometry.argument_object == 1 and geometry.goal_point is None
    socket = strip_block(state.config).socket_xy(1)
    assert geometry.second_point is not None
    assert np.linalg.norm(geometry.second_point[:2] - socket) < 0.08  # through z = 0


def test_an_edges_effects_are_the_relations_it_changes_on_its_object() -> None:
    from services.controller.engine.subgoal_text import edge_effects

    start = "small charger at (1, 2)\nsmall charger inside dock\nround charger inside dock\n"
    after = (
        "gripper closed at (1, 1)\nsmall charger at (1, 9)\ngripper grasped small charger\n"
        "round charger inside dock\nsmall charger left of round charger"
    )
    effects = edge_effects("grasp(small charger)", start, after)
    assert effects.added == {"gripper grasped small charger"}
    assert effects.removed == {"small charger inside dock"}
    assert effects.hold_in("gripper  grasped small charger\nround charger inside dock")
    assert not effects.hold_in("gripper grasped small charger\nsmall charger inside dock")
    assert not effects.hold_in("small charger at (1, 2)")
    assert edge_effects("grasp(small charger)", start, "").hold_in("anything")  # flat: no check


def test_importing_the_controller_first_keeps_offscreen_rendering() -> None:
    """mujoco picks its GL backend when first imported and `sim` sets it (egl): a controller
    module importing mujoco before sim left the evaluation's planner without segmentation
    boxes, so the order is checked in a fresh interpreter."""
    import subprocess
    import sys

    code = (
        "import pipelines.vine_eval.episodes, services.controller.policy_server\n"
        "import asyncio\n"
        "from sim.core.rendering import process_renderer\n"
        "from sim.core.tasks import load_task\n"
        "task = load_task('plug_insertion')\n"
        "seg = asyncio.run(process_renderer().segmentation(task.reset(0), 'scene', 64, 48))\n"
        "print(seg.shape)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=deadline_s(120)
    )
    assert out.returncode == 0 and "(48, 64, 2)" in out.stdout, out.stderr[-2000:]
