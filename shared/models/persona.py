"""MASK's cue and state spaces (section 4.3.1, Table 4.1), the persona service's contract.

A person's observation is five discrete cues: raised hands (0, 1, 2 above the nose),
distance (close, far), gaze (gaze, no gaze), hand motion (waving, not waving) and approach
(approach, static, leave): 3 x 2 x 2 x 2 x 3 = 72 observations. A robot state pairs one of
13 motions with one of 12 facial expressions (156 states). Table 4.1 numbers the motions
1-13 with "10" twice; the 13 names below are the table's, in its order.
"""

from __future__ import annotations

import itertools
import math
from typing import Literal, get_args

from pydantic import BaseModel, ConfigDict, Field

RaisedHands = Literal[0, 1, 2]
Distance = Literal["close", "far"]
Gaze = Literal["gaze", "no gaze"]
HandMotion = Literal["waving", "not waving"]
Approach = Literal["approach", "static", "leave"]

Motion = Literal[
    "wave hand big",
    "wave hand small",
    "look around",
    "attract to come closer",
    "small bow",
    "cry",
    "push away",
    "hide away",
    "read book",
    "standstill",
    "yawn",
    "teasing",
    "cross arms",
]
Face = Literal[
    "neutral",
    "smile",
    "cry",
    "angry",
    "scared",
    "excited",
    "reading book",
    "confused",
    "yes",
    "tongue out",
    "yawn",
    "nod head",
]
MOTIONS: tuple[str, ...] = get_args(Motion)
FACES: tuple[str, ...] = get_args(Face)

# The waist's seven yaw variants theta_w = -pi/3 + pi * i / 9, i = 0..6 (section 4.3.5): a
# decision's `yaw_index` indexes them, and the action library turns every motion by them.
WAIST_YAWS: tuple[float, ...] = tuple(-math.pi / 3 + math.pi * i / 9 for i in range(7))


def nearest_yaw(heading_rad: float) -> int:
    """The yaw variant nearest a heading in the robot frame (0 ahead, positive to the left);
    headings past +-60 degrees take the outermost variant."""
    wrapped = math.atan2(math.sin(heading_rad), math.cos(heading_rad))
    return min(range(len(WAIST_YAWS)), key=lambda i: abs(WAIST_YAWS[i] - wrapped))


class Observation(BaseModel):
    """One person's five cues, o(p) of Table 4.1."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)

    hands: RaisedHands = Field(description="Hands raised above the nose.")
    distance: Distance = Field(description="Close to the robot or far (threshold t_d).")
    gaze: Gaze = Field(description="Looking at the robot (gaze function g above t_g).")
    hand_motion: HandMotion = Field(description="A hand moving faster than t_v.")
    approach: Approach = Field(description="Nose moving towards the robot, away, or neither.")

    @property
    def index(self) -> int:
        """The observation's position in `all_observations()`, 0..71."""
        return all_observations().index(self)

    def describe(self) -> str:
        """The cues in words, as the persona infuser's prompts read them."""
        hands = {0: "no hands raised", 1: "one hand raised", 2: "both hands raised"}[self.hands]
        moving = {"approach": "approaching", "static": "static", "leave": "leaving"}
        return f"{hands}, {self.distance}, {self.gaze}, {self.hand_motion}, {moving[self.approach]}"


_OBSERVATIONS: tuple[Observation, ...] = tuple(
    Observation(hands=h, distance=d, gaze=g, hand_motion=m, approach=a)
    for h, d, g, m, a in itertools.product(
        get_args(RaisedHands),
        get_args(Distance),
        get_args(Gaze),
        get_args(HandMotion),
        get_args(Approach),
    )
)


def all_observations() -> tuple[Observation, ...]:
    """The observation space O, in a fixed order (72)."""
    return _OBSERVATIONS


class RobotState(BaseModel):
    """A state s = (f, m): a motion and the facial expression shown with it."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)

    motion: Motion = Field(description="One of the 13 motions.")
    face: Face = Field(description="One of the 12 facial expressions.")
