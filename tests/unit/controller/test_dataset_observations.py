"""Each recorded tick pairs an action with the observation it was chosen on, and datasets
recorded before that was so (the state after each action) are read shifted into it."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from services.controller.engine.dataset import observed_before_actions
from shared.conventions import OBSERVED_BEFORE_ACTION
from sim.core.tasks import load_task
from tests.support.controller_checkpoints import recorded_demonstrations

PER_TICK = ("qpos", "gripper_opening", "object_poses")


@pytest.fixture(scope="module")
def episode() -> dict[str, Any]:
    return recorded_demonstrations(1)[0]


def test_the_first_observation_is_the_reset_state(episode: dict[str, Any]) -> None:
    assert episode["observed"] == OBSERVED_BEFORE_ACTION
    task = load_task(episode["task"])
    start = task.observe(task.reset(int(episode["seed"]), task.config(episode["config"])))
    np.testing.assert_allclose(episode["qpos"][0], start["qpos"], atol=1e-6)
    assert episode["gripper_opening"][0] == pytest.approx(start["gripper_opening"], abs=1e-6)


def test_an_episode_recorded_after_its_actions_is_read_shifted(episode: dict[str, Any]) -> None:
    assert observed_before_actions(episode) is episode
    # what the earlier recorder wrote: tick t held the state after action t
    late = {k: v for k, v in episode.items() if k != "observed"}
    for key in PER_TICK:
        values = np.asarray(episode[key])
        late[key] = np.concatenate([values[1:], values[-1:] + 1.0])  # its last: unknown here
    read = observed_before_actions(late)
    for key in PER_TICK:
        np.testing.assert_allclose(read[key], episode[key], atol=1e-6)
    assert read["observed"] == OBSERVED_BEFORE_ACTION


def test_the_flat_policys_frames_see_the_fixtures_of_the_start_scene(
    episode: dict[str, Any],
) -> None:
    from services.controller.engine.camera import scene_geometry
    from services.controller.engine.dataset import build_frames
    from services.controller.engine.features import FeatureSpec

    spec = FeatureSpec(conditioning="scene", scene_points=6)
    frames = build_frames([episode], spec, horizon=16)
    blind = build_frames([episode], FeatureSpec(conditioning="instruction"), horizon=16)
    assert len(frames) == len(blind) == len(episode["action"])
    assert np.allclose(frames.done, blind.done)  # done in the episode's last frames
    assert np.allclose(frames.states[:, : blind.states.shape[1]], blind.states)
    start = spec.state_dim - spec.scene_dim
    flags = frames.states[:, start + 3 : start + 7 * 6 : 7]
    sockets = int(task_params(episode)["sockets"])
    assert (flags == [1.0] * (1 + sockets) + [0.0] * (5 - sockets)).all()  # dock and sockets
    # the fixtures do not move: the same points, as offsets from a moving gripper
    first = scene_geometry(
        episode["task"], episode["keyframes"][0]["text"], list(episode["object_poses"][0]), 6
    ).scene_points[1]
    assert first is not None
    eef_at = 7 + 3 + 8 * spec.max_objects
    for t in (0, len(frames) // 2, len(frames) - 1):
        eef = frames.states[t, eef_at : eef_at + 3]
        offset = frames.states[t, start + 7 : start + 10]
        np.testing.assert_allclose(offset, (first[:3] - eef) * 100.0, atol=1e-3)
    assert not np.allclose(frames.conditions[0], blind.conditions[0])  # the scene's names


def task_params(episode: dict[str, Any]) -> dict[str, Any]:
    task = load_task(episode["task"])
    return dict(task.config(episode["config"]).params)


def _goal_errors(episode: dict[str, Any], spec: Any, verb: str) -> list[float]:
    """The distances (m, in the table's plane) from each `verb` edge's goal point to where
    its object ended up."""
    from services.controller.engine.camera import edge_geometry
    from shared.scene_text import read_subgoal

    keyframes, poses = episode["keyframes"], episode["object_poses"]
    errors = []
    for k, subgoal in enumerate(episode["subgoals"]):
        if read_subgoal(subgoal["label"]).verb != verb:
            continue
        geometry = edge_geometry(
            episode["task"],
            subgoal["label"],
            keyframes[k]["text"],
            keyframes[k + 1]["text"],
            list(poses[subgoal["start"]]),
            spec.goal_shift(verb),
            spec.goal_plane(verb),
        )
        assert geometry.goal_point is not None and geometry.argument_object is not None
        ended = np.asarray(poses[min(subgoal["end"], len(poses) - 1)][geometry.argument_object][:3])
        errors.append(float(np.linalg.norm((geometry.goal_point - ended)[:2])))
    return errors


def test_goal_shifts_fitted_on_one_demonstration_correct_anothers_goal_points() -> None:
    import json

    from services.controller.engine.dataset import fit_goal_shifts
    from services.controller.engine.features import FeatureSpec

    fitted_on, measured_on = recorded_demonstrations(2)
    shifts = fit_goal_shifts([fitted_on], min_edges=1)
    assert {"grasp", "insert"} <= {verb for verb, *_ in shifts}
    assert fit_goal_shifts([fitted_on], min_edges=100) == ()
    spec = FeatureSpec(goal_shifts=shifts)
    assert FeatureSpec.from_json(json.loads(json.dumps(spec.to_json()))) == spec
    # An inserted charger sits above the table plane, so its unshifted goal point lies
    # centimetres beyond it along the camera's ray; the fitted shift brings it back.
    before = _goal_errors(measured_on, FeatureSpec(), "insert")
    after = _goal_errors(measured_on, spec, "insert")
    assert min(before) > 0.03
    assert max(after) < 0.03 and np.median(after) < 0.5 * np.median(before)


def test_the_goal_plane_fit_finds_the_height_its_points_lie_at() -> None:
    from services.controller.engine.camera import edge_geometry, pixel_middle, scene_camera
    from services.controller.engine.dataset import GOAL_PLANE_HEIGHTS, best_goal_plane

    camera = scene_camera("plug_insertion")
    grid = np.stack(np.meshgrid(np.linspace(0.35, 0.65, 4), np.linspace(-0.2, 0.2, 4)), -1)
    for height in (0.0, 0.08, 0.195):
        points = np.column_stack([grid.reshape(-1, 2), np.full(16, height)])
        pixels = camera.project(points)
        found = [(tuple(pixel), point) for pixel, point in zip(pixels, points, strict=True)]
        z, error = best_goal_plane("plug_insertion", found, GOAL_PLANE_HEIGHTS)
        assert z == pytest.approx(height, abs=0.005) and error < 0.002
        # on the table's plane, one shift cannot bring every point back
        if height > 0.05:
            assert best_goal_plane("plug_insertion", found, (0.0,))[1] > 0.01
    # edge_geometry back-projects a goal point onto the plane it is given
    node = "gripper at (10, 10)"
    after = "small charger at (150, 100)"
    geometry = edge_geometry("plug_insertion", "grasp(small charger)", node, after, [], None, 0.2)
    assert geometry.goal_point is not None
    expected = camera.backproject(pixel_middle((150, 100)), 0.2)
    np.testing.assert_allclose(geometry.goal_point, expected, atol=1e-6)


def test_goal_planes_and_their_shifts_are_fitted_per_verb_and_saved() -> None:
    import json

    from services.controller.engine.dataset import fit_goal_planes, fit_goal_shifts
    from services.controller.engine.features import FeatureSpec

    demonstrations = recorded_demonstrations(2)
    planes = fit_goal_planes(demonstrations, min_edges=1)
    assert {verb for verb, _ in planes} == {"grasp", "insert"}
    assert fit_goal_planes(demonstrations, min_edges=100) == ()
    spec = FeatureSpec(
        goal_planes=planes, goal_shifts=fit_goal_shifts(demonstrations, 1, planes=planes)
    )
    assert spec.goal_shifts != fit_goal_shifts(demonstrations, 1)  # fitted on the planes
    assert FeatureSpec.from_json(json.loads(json.dumps(spec.to_json()))) == spec
    assert spec.goal_plane("grasp") == dict(planes)["grasp"] and spec.goal_plane("wave") == 0.0


def test_a_feature_spec_saved_before_goal_planes_loads_without_them() -> None:
    from services.controller.engine.features import FeatureSpec

    saved = FeatureSpec(goal_shifts=(("insert", 0.01, -0.02, 0.03),)).to_json()
    del saved["goal_planes"]
    loaded = FeatureSpec.from_json(saved)
    assert loaded.goal_planes == () and loaded.goal_plane("insert") == 0.0


def test_training_frames_carry_the_shifted_goal_point(episode: dict[str, Any]) -> None:
    from services.controller.engine.dataset import build_frames
    from services.controller.engine.features import ARM_JOINTS, FeatureSpec

    plain = FeatureSpec()
    shifted = FeatureSpec(goal_shifts=(("insert", 0.01, -0.02, 0.03),))
    a, b = (build_frames([episode], spec, horizon=16) for spec in (plain, shifted))
    goal = ARM_JOINTS + 3 + 8 * plain.max_objects + 3 + 3 * plain.max_objects + 8
    offsets = b.states[:, goal : goal + 3] - a.states[:, goal : goal + 3]  # cm
    moved = np.abs(offsets).sum(axis=1) > 1e-4
    assert moved.any() and not moved.all()  # insert edges only
    np.testing.assert_allclose(
        offsets[moved], np.tile([1.0, -2.0, 3.0], (moved.sum(), 1)), atol=1e-3
    )


def test_system_1s_features_take_goal_planes_and_a_progress_cap_only_when_asked() -> None:
    from services.controller.train import feature_spec

    demonstrations = recorded_demonstrations(2)
    default = feature_spec("subgoal", demonstrations)
    assert default.goal_planes == () and default.goal_shifts and default.progress_cap == 400
    asked = feature_spec("subgoal", demonstrations, goal_planes=True, progress_cap=24)
    assert {verb for verb, _ in asked.goal_planes} == {"grasp", "insert"}
    assert asked.goal_shifts != default.goal_shifts and asked.progress_cap == 24
    flat = feature_spec("flat", demonstrations, goal_planes=True)
    assert flat.goal_planes == () and flat.goal_shifts == ()  # no edge, no goal point
