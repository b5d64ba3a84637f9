"""Coordinate-shift augmentation of System 2's training transitions."""

from __future__ import annotations

import random

import pytest

from services.planner.engine.coordinate_shift import (
    CoordinateShift,
    positions,
    shift_text,
)
from services.planner.engine.dataset import transitions_from_rows
from services.planner.engine.subgoal_grammar import relation_lines, scene_entities
from services.planner.engine.tokenizer import PlannerTokenizer
from services.planner.engine.training import EpochItems, TrainingConfig
from tests.unit.planner import synthetic

SCENE = (
    "gripper closed at (130, 62)\n"
    "small charger at (130, 62) box [121 55 139 70]\n"
    "strip socket 0 at (200, 100)\n"
    "gripper grasped small charger"
)


def test_a_shift_moves_every_position_and_box_and_nothing_else() -> None:
    moved = shift_text(SCENE, -30, 7)
    assert positions(moved) == ([100, 100, 170, 91, 109], [69, 69, 107, 62, 77])
    assert scene_entities(moved) == scene_entities(SCENE)  # `strip socket 0` keeps its 0
    assert relation_lines(moved) == relation_lines(SCENE)
    assert shift_text(moved, 30, -7) == SCENE


def test_an_offset_keeps_every_coordinate_in_the_image_and_within_its_bound() -> None:
    shift = CoordinateShift(max_shift=150, width=320, height=240)
    rng = random.Random(0)
    for _ in range(200):
        du, dv = shift.draw([SCENE], rng)
        assert abs(du) <= 150 and abs(dv) <= 150
        us, vs = positions(shift_text(SCENE, du, dv))
        assert min(us) >= 0 and max(us) <= 319 and min(vs) >= 0 and max(vs) <= 239
    assert CoordinateShift(max_shift=0).draw([SCENE], rng) == (0, 0)


def test_a_transition_moves_as_one_and_each_epoch_draws_anew() -> None:
    train = transitions_from_rows(synthetic.rows(4))
    shift = CoordinateShift(max_shift=20)
    first, again, other = shift.apply(train, 1), shift.apply(train, 1), shift.apply(train, 2)
    assert first == again and first != other
    for before, after in zip(train, first, strict=True):
        offsets = set()
        for old, new in ((before.scene, after.scene), (before.node, after.node)):
            (u0, v0), (u1, v1) = positions(old), positions(new)
            offsets |= {(b - a, d - c) for a, b, c, d in zip(u0, u1, v0, v1, strict=True)}
        assert len(offsets) == 1  # s0 and the node moved together
        assert (after.edge, after.history) == (before.edge, before.history)


def test_with_a_shift_every_number_of_the_image_is_one_token() -> None:
    rows = synthetic.rows(2)
    plain = PlannerTokenizer.from_sys2_rows(rows)
    numbered = PlannerTokenizer.from_sys2_rows(rows, numbers=CoordinateShift(10))
    assert len(plain.encode("(317, 203)")) > 5
    assert len(numbered.encode("(317, 203)")) == 5  # ( 317 , ␣203 )
    far = shift_text(synthetic.START, 250, 190)  # positions no synthetic scene has
    assert len(numbered.encode(far)) < len(plain.encode(far))
    assert numbered.decode(numbered.encode(far)) == far


def test_training_items_are_shifted_per_epoch_only_when_asked() -> None:
    train = transitions_from_rows(synthetic.rows(4))
    tok = PlannerTokenizer.from_sys2_rows(synthetic.rows(4), numbers=CoordinateShift(10))
    still = EpochItems(train, tok, TrainingConfig(name_dropout=0.0))
    assert still.epoch(0) is still.epoch(1)
    moving = EpochItems(train, tok, TrainingConfig(name_dropout=0.0, coordinate_shift=10))
    zero, one = moving.epoch(0), moving.epoch(1)
    assert len(zero) == len(one) == len(still)
    assert [i.sequence.ids for i in zero] != [i.sequence.ids for i in one]
    with pytest.raises(ValueError, match="coordinate_shift"):
        TrainingConfig(coordinate_shift=-1)


def test_a_rate_below_one_moves_that_share_of_the_transitions() -> None:
    train = transitions_from_rows(synthetic.rows(40))
    half = CoordinateShift(max_shift=20, rate=0.5).apply(train, 3)
    kept = sum(a == b for a, b in zip(train, half, strict=True))
    assert 0.3 * len(train) < kept < 0.7 * len(train)
    assert CoordinateShift(max_shift=20, rate=1.0).apply(train, 3) != train
    with pytest.raises(ValueError, match="coordinate_shift_rate"):
        TrainingConfig(coordinate_shift=10, coordinate_shift_rate=0.0)
