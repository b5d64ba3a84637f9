"""Behaviour selection (section 4.3.4): who the robot attends to, and what it does next.

The refined curiosity for turn-taking, Eq. 4.5:

    Phi^r(p) = min(Phi(p) / eps_d(Phi(p)) ** t_in, phi_max)   for the person of interest
    Phi^r(p) = min(Phi(p) * eps_i ** t_nn, phi_max)           for everyone else

t_in is how long the person of interest has been attended to, t_nn how long another person
has waited (since they were last attended to, or first seen). eps_d > 1 is dynamic: it
slows for a person showing strong interest (eps_d = 1 + decrease / (1 + Phi)), so an
engaged person keeps the robot longer; eps_i > 1 makes a waiting person more interesting.
Phi below zero (far, turned away) counts as zero here, so waiting never makes it worse.

The person of interest is the argmax of Phi^r. A decision is taken when the person of
interest changes or their observation does: s' = T(s'|s, o(p_in)) from the database. The
waist turns towards them: their heading, held to the nearest of the waist's seven yaws
theta_w = -pi/3 + pi * i / 9 (i = 0..6, section 4.3.5).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from services.persona.engine.behaviour_database import BehaviourDatabase
from services.persona.engine.perception import PersonReading
from shared.models.persona import WAIST_YAWS, Observation, RobotState, nearest_yaw


@dataclass(frozen=True)
class TurnTaking:
    decrease: float = 0.5  # eps_d = 1 + decrease / (1 + Phi)
    increase: float = 1.15  # eps_i, per second of waiting
    phi_max: float = 5.0
    # Attention held at least this long (unless the person leaves): right after a switch the
    # two people's Phi^r start again from their Phi, and without it the robot would turn
    # back and forth between two people of close interest (the seed leaves this open).
    min_attention_s: float = 2.0

    def __post_init__(self) -> None:
        if self.decrease <= 0 or self.increase <= 1 or self.phi_max <= 0:
            raise ValueError("need decrease > 0, increase > 1 and phi_max > 0 (Eq. 4.5)")


@dataclass(frozen=True)
class Decision:
    t: float
    person_of_interest: int | None
    state: RobotState
    observation: Observation | None  # the person of interest's
    yaw_index: int  # into WAIST_YAWS
    changed: bool  # a new state was taken from the database at this frame
    refined: dict[int, float]  # Phi^r per person in the frame

    @property
    def yaw_rad(self) -> float:
        return WAIST_YAWS[self.yaw_index]


@dataclass
class BehaviourSelector:
    database: BehaviourDatabase
    turn_taking: TurnTaking = field(default_factory=TurnTaking)

    def __post_init__(self) -> None:
        self.state = self.database.initial
        self.person: int | None = None
        self.observation: Observation | None = None
        self.attended_since = 0.0
        self.waiting_since: dict[int, float] = {}
        self.yaw_index = nearest_yaw(0.0)

    def refined(self, reading: PersonReading, t: float) -> float:
        """Phi^r(p), Eq. 4.5."""
        tt = self.turn_taking
        phi = max(0.0, reading.curiosity)
        if reading.id == self.person:
            decrease = 1.0 + tt.decrease / (1.0 + phi)
            return min(phi / decrease ** (t - self.attended_since), tt.phi_max)
        waited = t - self.waiting_since.setdefault(reading.id, t)
        return min(phi * tt.increase**waited, tt.phi_max)

    def step(self, t: float, readings: Sequence[PersonReading]) -> Decision:
        present = {r.id for r in readings}
        for person in [p for p in self.waiting_since if p not in present]:
            del self.waiting_since[person]  # left: their wait starts again if they return
        refined = {r.id: self.refined(r, t) for r in readings}
        changed = False
        if not readings:
            self.person, self.observation = None, None
            return Decision(t, None, self.state, None, self.yaw_index, False, refined)
        holding = (
            self.person in present and t - self.attended_since < self.turn_taking.min_attention_s
        )
        chosen = (
            next(r for r in readings if r.id == self.person)
            if holding
            else max(readings, key=lambda r: (refined[r.id], -r.id))
        )
        if chosen.id != self.person:
            if self.person is not None and self.person in present:
                self.waiting_since[self.person] = t
            self.waiting_since.pop(chosen.id, None)
            self.person, self.attended_since = chosen.id, t
            changed = True
        if chosen.observation != self.observation:
            changed = True
        self.observation = chosen.observation
        if changed:
            self.state = self.database.next_state(self.state, chosen.observation)
        self.yaw_index = nearest_yaw(chosen.heading_rad)
        return Decision(
            t, chosen.id, self.state, chosen.observation, self.yaw_index, changed, refined
        )
