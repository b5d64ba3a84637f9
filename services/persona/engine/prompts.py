"""The persona infuser's four prompts, as in the seed (Appendix C.3): motion selection,
expression integration, state initialisation and state transition. Each is a system part
and a user part; `ChoicePrompt.prefix` ends where the answer's label begins, so a label can
be scored as its continuation, and `ChoicePrompt.free_text` is the same prompt left open for
a server that gives no logprobs. States are written as their motions' names, as the seed
does ("to simplify the notations to LLM").

Bump PROMPT_VERSION when a prompt changes: it is part of every database's version."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from shared.models.persona import MOTIONS, Observation

PROMPT_VERSION = "c3-1"
NEUTRAL_PERSONA = "N/A"  # the content-free input of contextual calibration

_SYSTEM = (
    "I am {persona} robot that is interacting with users. I can interact with the users by "
    "motions, depending on the user's actions. I want to make a finite-state machine to "
    "interact with the user. I have a set of motions that I can do, and I have a set of "
    "observations that I can observe from the user. I can conduct the following actions: "
    "{motions}"
)
_OBSERVATIONS = (
    "\n\nWe have 4 different observations:\n\n"
    "1. hand up: The number of person's raised hand\n"
    "2. distance: The distance between the person and the robot\n"
    "3. gaze: The gaze of the person on the robot\n"
    "4. hand velocity: The velocity of the person's hand. This would mean how fast the "
    "person's hand is waving.\n"
    "5. approaching vel: The velocity of the person's approaching to the robot. This would "
    "mean how fast the person is approaching the robot."
)


def motion_count_bounds(total: int = len(MOTIONS)) -> tuple[int, int]:
    """'at least 0.25 M and at most 0.5 M motions' (M = 13: 4 to 6)."""
    return math.ceil(0.25 * total), math.floor(0.5 * total)


@dataclass(frozen=True)
class ChoicePrompt:
    system: str
    user: str
    answer: str  # what the assistant's turn starts with, up to the label

    @property
    def free_text(self) -> str:
        return f"System: {self.system}\n\nUser: {self.user}\n\nAssistant:"

    @property
    def prefix(self) -> str:
        return f"{self.free_text} {self.answer}"


def _listed(labels: Sequence[str]) -> str:
    return ", ".join(labels)


def describe_observation(observation: Observation) -> str:
    """The seed's observation names, one value each."""
    return (
        f"hand up: {observation.hands}, distance: {observation.distance}, "
        f"gaze: {observation.gaze}, hand velocity: {observation.hand_motion}, "
        f"approaching vel: {observation.approach}"
    )


def motion_selection(persona: str) -> ChoicePrompt:
    low, high = motion_count_bounds()
    motions = _listed(MOTIONS)
    return ChoicePrompt(
        system=_SYSTEM.format(persona=persona, motions=motions) + _OBSERVATIONS,
        user=(
            f"You are {persona} robot that is interacting with users. Choose motions that you "
            f"want to play, considering your persona. Choose at least {low} and at most {high} "
            "motions. Try to choose the minimum motion that only fits your persona. Please "
            f"choose from the following motions: {motions}\nPlease answer in the following "
            "format: state 1, state 2, Try to choose different meanings of motions that can "
            "be used in different situations"
        ),
        answer="state 1:",
    )


def expression_integration(
    persona: str, selected: Sequence[str], motion: str, faces: Sequence[str]
) -> ChoicePrompt:
    return ChoicePrompt(
        system=_SYSTEM.format(persona=persona, motions=_listed(selected)),
        user=(
            "For each state, we want to estimate the facial expression of the motion. The "
            f"facial expression should be in the following labels: {_listed(faces)}\n\n"
            f"What would be the facial expressions for state {motion} Please answer in "
            f"following format:\n\n{motion}: face Please adapt the robot persona, {persona} , "
            "and give explanation for your answer."
        ),
        answer=f"{motion}:",
    )


def initial_state(persona: str, selected: Sequence[str]) -> ChoicePrompt:
    return ChoicePrompt(
        system=_SYSTEM.format(persona=persona, motions=_listed(selected)),
        user=(
            f"which state should the robot start with? Please adapt the robot persona, "
            f"{persona} and the answer should be in the following format: state: , with the "
            "explanation"
        ),
        answer="state:",
    )


def transition(
    persona: str, selected: Sequence[str], current: str, observation: str
) -> ChoicePrompt:
    return ChoicePrompt(
        system=_SYSTEM.format(persona=persona, motions=_listed(selected)) + _OBSERVATIONS,
        user=(
            f"what would be the next state from {current} ? The robot observations: "
            f"{observation}\n\nTry to answer in a way that fits the persona of the robot and "
            "the current state. In addition, just generate one candidate, and you can choose "
            "the same state as the next state. Try to generate diverse states that use all "
            "different motions and different motions from the different observations. Please "
            "generate the explanation for the answer first and choose one motion"
        ),
        answer="next state:",
    )
