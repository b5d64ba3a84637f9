"""What System 1 reads from texts and observations."""

from __future__ import annotations

import numpy as np
import pytest

from services.controller.engine.features import (
    Condition,
    FeatureSpec,
    RobotState,
    encode_condition,
    encode_state,
)
from services.controller.engine.subgoal_text import hashed_words, node_centers, parse_edge

SCENE = """gripper open at (130, 10)
small charger at (107, 112) box [101 105 113 119]
strip socket 0 at (186, 113)
small charger inside dock"""


def test_edges_parse_into_a_verb_and_arguments() -> None:
    assert parse_edge("insert(small charger, strip socket 0)").args == (
        "small charger",
        "strip socket 0",
    )
    assert parse_edge("grasp(Small Charger)").verb == "grasp"
    assert parse_edge("wave").args == ()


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
    )


def test_state_carries_joints_gripper_and_present_objects() -> None:
    spec = FeatureSpec()
    out = encode_state(spec, _state(2))
    assert out.shape == (spec.state_dim,)
    assert np.allclose(out[:7], np.arange(7)) and out[7] == 1.0
    assert _state(2).target[0] == 0.5  # chunks are decoded against the tracked targets
    flags = out[10 + 7 :: 8]
    assert flags.tolist() == [1.0, 1.0, 0.0]


def test_the_flat_baseline_sees_the_instruction_only() -> None:
    condition = Condition("plug it", "grasp(small charger)", SCENE, SCENE)
    subgoal = encode_condition(FeatureSpec(), condition)
    flat = encode_condition(FeatureSpec(conditioning="instruction"), condition)
    assert subgoal.shape == flat.shape
    assert np.allclose(subgoal[:32], flat[:32]) and not flat[32:].any() and subgoal[32:].any()
    # the edge's argument is located in the scene
    assert np.allclose(subgoal[96:99], [107 / 320, 112 / 240, 1.0])


def test_unknown_conditioning_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown conditioning"):
        FeatureSpec(conditioning="vision")
