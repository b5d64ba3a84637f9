"""Kinematic people from COCO-17 keypoints, and the persona_stage task: the face channel,
the `people` field of a command, observations, and a stage that never ends."""

import numpy as np
import pytest

from shared.models.persona import FACES
from sim.core.commands import CommandRefused
from sim.core.people import skeleton
from sim.core.people.behaviours import pose_stream
from sim.core.persona.command_people import parse_people
from sim.core.persona.people import HIDDEN_Z, assign_slots, body_name
from sim.core.tasks import load_task
from sim.stream_frames import FrameRejected, parse_command


def _person(x: float, y: float, **kw: object) -> np.ndarray:
    return skeleton.keypoints(skeleton.Pose(x, y, skeleton.facing_robot(x, y), **kw))


def _positions(state, body: str) -> np.ndarray:
    return state.data.xpos[state.model.body(body).id]


def test_people_are_placed_on_their_keypoints_and_the_rest_hidden() -> None:
    task = load_task("persona_stage")
    state = task.reset(0)
    ahead, aside = _person(1.5, 0.2, right_hand_up=True), _person(2.5, -1.0)
    fields = task.parse_command_fields({"people": {"7": ahead.tolist(), "3": aside}})
    state = task.apply_command_fields(state, fields)
    slots = state.info["people"]
    assert slots == {"3": 0, "7": 1}
    k = skeleton
    head = _positions(state, body_name(1, "head"))
    assert np.allclose(head[:2], ahead[[k.NOSE, k.L_EAR, k.R_EAR]].mean(axis=0)[:2])
    forearm = _positions(state, body_name(1, "forearm_r"))
    assert np.allclose(forearm, (ahead[k.R_ELBOW] + ahead[k.R_WRIST]) / 2)
    assert forearm[2] > head[2] - 0.2  # the raised hand is up
    torso = _positions(state, body_name(0, "torso"))
    assert np.allclose(torso[:2], [2.5, -1.0], atol=0.05)
    for slot in (2, 3):
        assert _positions(state, body_name(slot, "head"))[2] == pytest.approx(HIDDEN_Z)
    obs = task.observe(state)
    assert obs["people"] == ["3", "7"]
    # One leaves: its slot is emptied, the other keeps its slot (and its shirt).
    state = task.apply_command_fields(state, {"people": {"7": ahead}})
    assert state.info["people"] == {"7": 1}
    assert _positions(state, body_name(0, "head"))[2] == pytest.approx(HIDDEN_Z)


def test_slots_stay_with_their_tracks() -> None:
    assert assign_slots({}, ["4", "9"]) == {"4": 0, "9": 1}
    assert assign_slots({"4": 0, "9": 1}, ["9", "12"]) == {"9": 1, "12": 0}


@pytest.mark.parametrize(
    ("people", "match"),
    [
        ([1, 2], "must be a map"),
        ({str(i): np.zeros((17, 3)) for i in range(5)}, "at most 4"),
        ({"x": np.zeros((17, 3))}, "track ids"),
        ({"1": np.zeros((17, 2))}, r"shape \(17, 3\)"),
        ({"1": [[0.0, 0.0]] * 17}, r"shape \(17, 3\)"),
        ({"1": np.full((17, 3), np.nan)}, "NaN"),
        ({"1": [["a", 0, 0]] * 17}, "numbers"),
        ({"1": np.full((17, 3), 1e6)}, "beyond"),
    ],
)
def test_bad_people_are_refused_naming_the_field(people: object, match: str) -> None:
    with pytest.raises(CommandRefused, match=match) as refused:
        parse_people(people)
    assert "people" in str(refused.value)


def test_a_bad_people_frame_is_a_1007_before_anything_runs() -> None:
    task = load_task("persona_stage")
    payload = {"seq": 0, "action": np.zeros(21), "people": {"1": np.zeros((3, 3))}}
    with pytest.raises(FrameRejected) as rejected:
        parse_command(payload, True, task.limiter, -1, 64, task.parse_command_fields)
    assert rejected.value.code == 1007 and "people" in rejected.value.reason
    good = {**payload, "people": {1: _person(1.2, 0.0)}}
    command = parse_command(good, True, task.limiter, -1, 64, task.parse_command_fields)
    assert set(command.fields["people"]) == {"1"}


def test_the_face_channel_is_rounded_clamped_and_observed() -> None:
    task = load_task("persona_stage")
    state = task.reset(0)
    assert task.observe(state)["face"] == "neutral"
    state = task.step(state, np.append(task.robot.home, 4.6))
    assert state.gripper == 5 and task.observe(state)["face"] == FACES[5] == "excited"
    state = task.step(state, np.append(task.robot.home, 40.0))  # switches in one tick
    assert task.observe(state)["face"] == "nod head" and state.clamped


def test_the_stage_never_ends_and_tracks_a_motion() -> None:
    from sim.core.persona.action_library import library

    task = load_task("persona_stage")
    state = task.reset(0)
    actions = library().actions(task.robot.home, "wave hand big", 3, face=1)
    for action in [*actions, *[actions[-1]] * 10]:  # the motion, then half a second still
        state = task.step(state, action)
    assert state.outcome.status == "running" and not state.rate_limited
    assert state.tick == len(actions) + 10
    obs = task.observe(state)
    assert np.abs(obs["qpos"] - actions[-1, :-1]).max() < 0.05  # the servos followed
    assert np.isfinite(obs["eef_pos"]).all() and obs["eef_pos"][2] > 1.3


def test_a_scripted_behaviour_streams_into_the_stage() -> None:
    task = load_task("persona_stage")
    state = task.reset(0)
    for _, frame in list(pose_stream("group_of_4", seed=2))[:10]:
        fields = task.parse_command_fields({"people": {str(t): p for t, p in frame.items()}})
        state = task.apply_command_fields(state, fields)
        state = task.step(state, np.append(task.robot.home, 0))
    assert 1 <= len(task.observe(state)["people"]) <= 4
