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
