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


def test_the_end_effector_is_read_or_computed_from_the_joints() -> None:
    from sim.core.tasks import load_task

    task = load_task("plug_insertion")
    obs = task.observe(task.reset(0, task.default_config()))
    sent, _, _, _ = parse_observation(
        {"qpos": obs["qpos"], "prompt": "go", "eef_pos": [0.1, 0.2, 0.3], "argument_object": 1},
        3,
        "plug_insertion",
    )
    assert np.allclose(sent.eef, [0.1, 0.2, 0.3]) and sent.argument_object == 1
    computed, _, _, _ = parse_observation({"qpos": obs["qpos"], "prompt": "go"}, 3, task.name)
    assert computed.eef is not None and np.allclose(computed.eef, obs["eef_pos"], atol=1e-5)
    assert computed.argument_object is None  # matched by the server from `node`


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
        ({"qpos": [0.0] * 7, "prompt": "go", "eef_pos": [0.0, 1.0]}, r"shape \(3,\)"),
        ({"qpos": [0.0] * 7, "prompt": "go", "eef_pos": [np.inf] * 3}, "NaN or infinite"),
        ({"qpos": [0.0] * 7, "prompt": "go", "argument_object": 3}, "argument_object"),
        ({"qpos": [0.0] * 7, "prompt": "go", "argument_object": "a"}, "argument_object"),
    ],
)
def test_bad_observations_say_what_is_wrong(obs: object, message: str) -> None:
    with pytest.raises(BadObservation, match=message):
        parse_observation(obs, 3)
