"""One persona's interaction with the people in front of it: the perception engine and the
behaviour selection, frame by frame (sections 4.3.3-4.3.4). HTTP-free: the service's pose
stream, the evaluation and the benchmark all drive this."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from services.persona.engine.behaviour_database import BehaviourDatabase
from services.persona.engine.behaviour_selection import BehaviourSelector, Decision, TurnTaking
from services.persona.engine.perception import PerceptionEngine, PersonReading
from shared.models.persona import RobotState
from shared.settings.persona import PerceptionSettings


@dataclass(frozen=True)
class Step:
    decision: Decision
    readings: list[PersonReading]


class Interaction:
    def __init__(
        self,
        database: BehaviourDatabase,
        perception: PerceptionSettings | None = None,
        turn_taking: TurnTaking | None = None,
        state: RobotState | None = None,
    ) -> None:
        self.perception = PerceptionEngine(perception)
        self.selector = BehaviourSelector(database, turn_taking or TurnTaking())
        if state is not None and state in database.states:
            self.selector.state = state  # a restored session goes on from where it was
        self.frames = 0
        self.decisions = 0

    @property
    def state(self) -> RobotState:
        return self.selector.state

    def step(self, t: float, layout: str, people: Mapping[int, Any]) -> Step:
        """One pose frame; a bad frame raises BadPoseFrame or UnknownLayout and changes
        nothing."""
        readings = self.perception.update(t, layout, people)
        decision = self.selector.step(t, readings)
        self.frames += 1
        self.decisions += int(decision.changed)
        return Step(decision, readings)
