"""Behaviour traces: the scripted situations (sim/core/people) played to a persona's
behaviour database through the same interaction engine the service runs, frame by frame."""

from __future__ import annotations

from dataclasses import dataclass

from services.persona.engine.behaviour_database import BehaviourDatabase
from services.persona.engine.interaction import Interaction
from shared.models.persona import Observation, RobotState
from sim.core.people.behaviours import BEHAVIOURS, StreamOptions, pose_stream

SITUATIONS: tuple[str, ...] = tuple(BEHAVIOURS)


@dataclass(frozen=True)
class Segment:
    """One state held from `start_s` to `end_s`, taken on the person of interest's cues."""

    start_s: float
    end_s: float
    state: RobotState
    cues: Observation | None  # None: the initial state, or nobody there


@dataclass(frozen=True)
class Trace:
    situation: str
    seed: int
    segments: tuple[Segment, ...]
    decisions: int  # states taken from the database (a repeat of the same state counts)
    repeats: int  # of those, the same state as before

    def time_share(self) -> dict[RobotState, float]:
        total = sum(s.end_s - s.start_s for s in self.segments) or 1.0
        share: dict[RobotState, float] = {}
        for s in self.segments:
            share[s.state] = share.get(s.state, 0.0) + (s.end_s - s.start_s) / total
        return share


def play(database: BehaviourDatabase, situation: str, seed: int, options: StreamOptions) -> Trace:
    interaction = Interaction(database)
    segments: list[Segment] = []
    start, state, cues = 0.0, interaction.state, None
    decisions = repeats = 0
    t = 0.0
    for t, people in pose_stream(situation, seed, options):
        decision = interaction.step(t, "coco17", people).decision
        if not decision.changed:
            continue
        decisions += 1
        if decision.state == state:
            repeats += 1
            continue
        segments.append(Segment(start, t, state, cues))
        start, state, cues = t, decision.state, decision.observation
    segments.append(Segment(start, max(t, start), state, cues))
    return Trace(situation, seed, tuple(segments), decisions, repeats)
