"""The perception engine on synthetic bodies with known cues (both layouts)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from services.persona.engine.keypoint_layouts import LAYOUTS, UnknownLayout
from services.persona.engine.perception import BadPoseFrame, PerceptionEngine
from shared.models.persona import FACES, MOTIONS, Observation, all_observations
from shared.settings.persona import PerceptionSettings


def body(
    layout: str,
    at: tuple[float, float] = (2.0, 0.0),
    facing_robot: bool = True,
    hands_up: int = 0,
    wrist_offset: float = 0.0,
) -> np.ndarray:
    """A standing person in the robot frame: the nose 1.6 m up, eyes 5 cm above and 2 cm
    behind it, wrists at the hips unless raised; facing the robot or away from it."""
    spec = LAYOUTS[layout]
    x, y = at
    toward = -np.array([x, y]) / math.hypot(x, y)  # unit vector from the person to the robot
    if not facing_robot:
        toward = -toward
    left = np.array([-toward[1], toward[0]])  # the person's left, seen from above
    points = np.zeros((spec.joints, 3))
    points[:] = [x, y, 1.0]
    base = np.array([x, y])
    points[spec.nose] = [*(base + 0.1 * toward), 1.6]
    points[spec.left_eye] = [*(base + 0.08 * toward + 0.03 * left), 1.65]
    points[spec.right_eye] = [*(base + 0.08 * toward - 0.03 * left), 1.65]
    for i, wrist in enumerate((spec.left_wrist, spec.right_wrist)):
        side = left if i == 0 else -left
        height = 1.8 if i < hands_up else 0.9
        points[wrist] = [*(base + 0.25 * side + wrist_offset * left), height]
    return points


def test_the_spaces_are_table_4_1() -> None:
    assert len(all_observations()) == 72 and len(set(all_observations())) == 72
    assert len(MOTIONS) == 13 and len(FACES) == 12
    assert all_observations()[5].index == 5
    o = Observation(hands=1, distance="close", gaze="gaze", hand_motion="waving", approach="leave")
    assert o.describe() == "one hand raised, close, gaze, waving, leaving"


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_cues_of_a_person_facing_the_robot_close_with_a_hand_up(layout: str) -> None:
    engine = PerceptionEngine()
    (reading,) = engine.update(0.0, layout, {7: body(layout, at=(1.0, 0.2), hands_up=1)})
    o = reading.observation
    assert (o.hands, o.distance, o.gaze) == (1, "close", "gaze")
    assert (o.hand_motion, o.approach) == ("not waving", "static")
    assert reading.gaze > 0.5 and reading.heading_rad == pytest.approx(
        math.atan2(0.2 - 0.1 * 0.2 / math.hypot(1, 0.2), 1.0 - 0.1 / math.hypot(1, 0.2)), abs=1e-6
    )
    (away,) = PerceptionEngine().update(0.0, layout, {7: body(layout, facing_robot=False)})
    assert away.observation.gaze == "no gaze" and away.gaze < 0
    assert away.observation.distance == "far"


def test_waving_and_approaching_show_after_the_hold_and_do_not_flicker() -> None:
    settings = PerceptionSettings(hold_s=0.3)
    engine = PerceptionEngine(settings)
    shown = []
    for k in range(30):  # 1 s at 30 fps, walking in at 0.6 m/s, the left hand swinging
        t = k / 30
        wave = 0.15 * math.sin(2 * math.pi * 2 * t)
        people = {1: body("coco17", at=(3.0 - 0.6 * t, 0.0), wrist_offset=wave)}
        (reading,) = engine.update(t, "coco17", people)
        shown.append(reading.observation)
    assert shown[0].hand_motion == "not waving" and shown[0].approach == "static"
    assert shown[-1].hand_motion == "waving" and shown[-1].approach == "approach"
    # each cue switched once: no flicker back and forth
    for cue in ("hand_motion", "approach"):
        values = [getattr(o, cue) for o in shown]
        assert sum(a != b for a, b in itertools.pairwise(values)) == 1


def test_curiosity_prefers_the_engaged_person_and_grows_with_sighting() -> None:
    engine = PerceptionEngine()
    first = None
    for k in range(40):
        t = k / 20
        readings = engine.update(
            t,
            "zed34",
            {
                1: body("zed34", at=(1.2, 0.3), hands_up=2),
                2: body("zed34", at=(3.5, -1.0), facing_robot=False),
            },
        )
        if first is None:
            first = readings
    assert [r.id for r in readings] == [1, 2]
    assert readings[0].curiosity > readings[1].curiosity
    assert first is not None and first[0].curiosity == 0.0  # habituation: nothing at first sight
    assert readings[0].curiosity > 0.0


def test_people_come_and_go_by_tracking_id() -> None:
    engine = PerceptionEngine(PerceptionSettings(forget_s=1.0))
    engine.update(0.0, "coco17", {1: body("coco17"), 2: body("coco17", at=(2.0, 1.0))})
    engine.update(0.5, "coco17", {1: body("coco17")})
    assert set(engine.tracks) == {1, 2}  # 2 not seen for 0.5 s: still tracked
    engine.update(1.6, "coco17", {1: body("coco17")})
    assert set(engine.tracks) == {1}  # gone past forget_s
    (back,) = engine.update(1.7, "coco17", {2: body("coco17", at=(2.0, 1.0))})
    assert back.seen_s == 0.0  # a new track


@pytest.mark.parametrize(
    ("frame", "field"),
    [
        ({1: np.zeros((16, 3))}, "people.1.keypoints"),
        ({1: np.full((17, 3), np.nan)}, "people.1.keypoints"),
        ({1: [["a"] * 3] * 17}, "people.1.keypoints"),
    ],
)
def test_a_bad_frame_is_refused_and_changes_nothing(frame: dict, field: str) -> None:
    engine = PerceptionEngine()
    engine.update(0.0, "coco17", {1: body("coco17")})
    before = (dict(engine.tracks), engine.last_t)
    with pytest.raises(BadPoseFrame) as refused:
        engine.update(0.1, "coco17", frame)
    assert refused.value.field == field
    assert (dict(engine.tracks), engine.last_t) == before


def test_time_going_back_and_an_unknown_layout_are_refused() -> None:
    engine = PerceptionEngine()
    engine.update(1.0, "coco17", {1: body("coco17")})
    with pytest.raises(BadPoseFrame) as back:
        engine.update(0.5, "coco17", {1: body("coco17")})
    assert back.value.field == "t"
    with pytest.raises(UnknownLayout) as unknown:
        engine.update(2.0, "openpose25", {})
    assert "coco17" in unknown.value.message and unknown.value.field == "layout"
