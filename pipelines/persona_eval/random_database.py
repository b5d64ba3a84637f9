"""The control: a behaviour database drawn at random (its motions, faces, initial state and
every transition), with no persona behind it. A judge that picks personas from accounts of
random databases must fall near chance, or the judge reads something other than behaviour."""

from __future__ import annotations

import random

from services.persona.engine.behaviour_database import BehaviourDatabase
from services.persona.engine.prompts import motion_count_bounds
from shared.models.persona import FACES, MOTIONS, RobotState, all_observations


def random_database(seed: int) -> BehaviourDatabase:
    rng = random.Random(seed)
    low, high = motion_count_bounds()
    motions = sorted(rng.sample(MOTIONS, rng.randint(low, high)), key=MOTIONS.index)
    states = tuple(RobotState(motion=m, face=rng.choice(FACES)) for m in motions)  # type: ignore[arg-type]
    transitions = {
        (s, o): rng.randrange(len(states))
        for s in range(len(states))
        for o in range(len(all_observations()))
    }
    return BehaviourDatabase(states, rng.choice(states), transitions)
