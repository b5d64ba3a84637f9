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
