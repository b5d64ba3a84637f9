"""A persona's behaviour database D = {T(s'|s, o)} (section 4.3.2, Eq. 4.2): its states (the
motions the persona uses, each with its face), the initial state, and one deterministic
transition for every (state, observation) pair. Built by the persona infuser; read by the
behaviour selection. A database with a gap is refused: it is never served as complete."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from shared.domain_errors import InvalidInput
from shared.models.persona import Observation, RobotState, all_observations


class IncompleteDatabase(InvalidInput):
    """A transition is missing, or names a state the database does not hold."""


@dataclass(frozen=True)
class BehaviourDatabase:
    states: tuple[RobotState, ...]
    initial: RobotState
    # (index into states, index into all_observations()) -> index into states
    transitions: Mapping[tuple[int, int], int]

    def __post_init__(self) -> None:
        if not self.states:
            raise IncompleteDatabase("a behaviour database needs at least one state")
        if self.initial not in self.states:
            raise IncompleteDatabase(f"the initial state {self.initial} is not one of its states")
        count = len(all_observations())
        for s in range(len(self.states)):
            for o in range(count):
                target = self.transitions.get((s, o))
                if target is None or not 0 <= target < len(self.states):
                    observation = all_observations()[o].describe()
                    raise IncompleteDatabase(
                        f"no valid transition from {self.states[s]} on '{observation}'"
                    )

    def next_state(self, state: RobotState, observation: Observation) -> RobotState:
        """T(s'|s, o): the one s' with probability 1."""
        return self.states[self.transitions[(self.states.index(state), observation.index)]]

    def to_json(self) -> dict[str, Any]:
        return {
            "states": [s.model_dump() for s in self.states],
            "initial": self.initial.model_dump(),
            "transitions": [[s, o, target] for (s, o), target in sorted(self.transitions.items())],
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> BehaviourDatabase:
        return cls(
            states=tuple(RobotState.model_validate(s) for s in data["states"]),
            initial=RobotState.model_validate(data["initial"]),
            transitions={(int(s), int(o)): int(t) for s, o, t in data["transitions"]},
        )
