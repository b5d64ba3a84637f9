"""Behaviour selection: turn-taking by refined curiosity (Eq. 4.5), decisions only when the
person of interest or their observation changes, the database's transition, the waist yaw."""

from __future__ import annotations

import math

import pytest

from services.persona.engine.behaviour_database import BehaviourDatabase, IncompleteDatabase
from services.persona.engine.behaviour_selection import (
    WAIST_YAWS,
    BehaviourSelector,
    TurnTaking,
    nearest_yaw,
)
from services.persona.engine.perception import PersonReading
from shared.models.persona import Observation, RobotState, all_observations

STATES = (
    RobotState(motion="standstill", face="neutral"),
    RobotState(motion="wave hand big", face="smile"),
    RobotState(motion="hide away", face="scared"),
)
CALM = Observation(
    hands=0, distance="far", gaze="no gaze", hand_motion="not waving", approach="static"
)
WAVING = Observation(hands=1, distance="far", gaze="gaze", hand_motion="waving", approach="static")


def database() -> BehaviourDatabase:
    # A persona that waves back at any waving and stands still otherwise.
    transitions = {
        (s, o.index): 1 if o.hand_motion == "waving" else 0
        for s in range(len(STATES))
        for o in all_observations()
    }
    return BehaviourDatabase(STATES, STATES[0], transitions)


def reading(person: int, curiosity: float, observation: Observation = CALM, heading: float = 0.0):
    return PersonReading(
        id=person,
        observation=observation,
        curiosity=curiosity,
        heading_rad=heading,
        distance_m=2.0,
        gaze=0.0,
        hand_speeds_m_s=(0.0, 0.0),
        approach_m_s=0.0,
        seen_s=1.0,
    )


def test_a_database_with_a_gap_is_refused_and_one_round_trips() -> None:
    whole = database()
    assert BehaviourDatabase.from_json(whole.to_json()) == whole
    gap = dict(whole.transitions)
    del gap[(2, 71)]
    with pytest.raises(IncompleteDatabase, match="no valid transition"):
        BehaviourDatabase(STATES, STATES[0], gap)
    with pytest.raises(IncompleteDatabase):
        BehaviourDatabase(STATES, RobotState(motion="cry", face="cry"), whole.transitions)


def test_decisions_come_only_with_a_change_of_observation_or_person() -> None:
    selector = BehaviourSelector(database())
    first = selector.step(0.0, [reading(1, 1.0)])
    assert first.changed and first.person_of_interest == 1 and first.state == STATES[0]
    same = selector.step(0.1, [reading(1, 1.0)])
    assert not same.changed
    waving = selector.step(0.2, [reading(1, 1.0, WAVING)])
    assert waving.changed and waving.state == STATES[1]  # T(s' | s, o): waves back
    nobody = selector.step(0.3, [])
    assert nobody.person_of_interest is None and nobody.state == STATES[1]


def test_turn_taking_passes_attention_to_the_one_who_waited() -> None:
    selector = BehaviourSelector(database(), TurnTaking(min_attention_s=2.0))
    people = [reading(1, 2.0, heading=0.5), reading(2, 1.8, heading=-0.5)]
    order = [selector.step(k / 10, people).person_of_interest for k in range(200)]
    assert order[0] == 1  # the more curious first
    switches = [k for k in range(1, 200) if order[k] != order[k - 1]]
    assert switches, "attention never passed to the person waiting"
    # never sooner than the minimum attention, and both people get turns
    assert all(b - a >= 20 for a, b in zip([0, *switches], switches, strict=False))
    assert set(order) == {1, 2}


def test_the_waist_turns_to_the_nearest_of_its_seven_yaws() -> None:
    assert len(WAIST_YAWS) == 7
    assert WAIST_YAWS[0] == pytest.approx(-math.pi / 3) and WAIST_YAWS[-1] == pytest.approx(
        math.pi / 3
    )
    assert nearest_yaw(0.0) == 3 and nearest_yaw(2.0) == 6 and nearest_yaw(-0.4) == 2
    decision = BehaviourSelector(database()).step(0.0, [reading(1, 1.0, heading=0.7)])
    assert decision.yaw_rad == pytest.approx(WAIST_YAWS[nearest_yaw(0.7)])


def test_turn_taking_settings_are_checked() -> None:
    with pytest.raises(ValueError):
        TurnTaking(increase=1.0)
