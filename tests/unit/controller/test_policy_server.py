"""Validation of the openpi-compatible policy stream's observations."""

from __future__ import annotations

import numpy as np
import pytest

from services.controller.policy_server import BadObservation, parse_observation


def test_both_key_spellings_are_read() -> None:
    state, condition, samples, _steps = parse_observation(
        {"observation/state": np.arange(9.0), "observation/objects": np.zeros(14), "prompt": "go"},
        3,
    )
    assert state.gripper == 7.0 and len(state.objects) == 2 and condition.instruction == "go"
    state, condition, samples, _ = parse_observation(
        {"qpos": [0.0] * 7, "gripper": 1.0, "prompt": "go", "edge": "grasp(a)", "samples": 4}, 3
    )
    assert state.gripper == 1.0 and condition.edge == "grasp(a)" and samples == 4


@pytest.mark.parametrize(
    ("obs", "message"),
    [
        ([1, 2], "must be a map"),
        ({"prompt": "go"}, "send qpos"),
        ({"qpos": [0.0] * 6, "prompt": "go"}, r"shape \(7,\)"),
        ({"qpos": [float("nan")] * 7, "prompt": "go"}, "NaN"),
        ({"qpos": [0.0] * 7}, "prompt is required"),
        ({"qpos": [0.0] * 7, "prompt": "go", "objects": np.zeros(8)}, "7 numbers"),
        ({"qpos": [0.0] * 7, "prompt": "go", "objects": np.zeros((4, 7))}, "at most 3"),
        ({"qpos": [0.0] * 7, "prompt": "go", "samples": 99}, "samples"),
        ({"qpos": ["x"] * 7, "prompt": "go"}, "numeric"),
    ],
)
def test_bad_observations_say_what_is_wrong(obs: object, message: str) -> None:
    with pytest.raises(BadObservation, match=message):
        parse_observation(obs, 3)
