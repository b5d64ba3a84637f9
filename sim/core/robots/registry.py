"""Registry of robot builders; an unknown name fails with the list of known ones."""

from __future__ import annotations

from collections.abc import Callable

from sim.core.persona import robot as persona_robot
from sim.core.robots.base import JointRobot
from sim.core.robots.panda import build_panda

ROBOTS: dict[str, Callable[[], JointRobot]] = {
    "panda": build_panda,
    # Looked up when called: the persona module imports this package's base in turn.
    "gr1_persona": lambda: persona_robot.build_persona_robot(),
}


def load_robot(name: str) -> JointRobot:
    try:
        builder = ROBOTS[name]
    except KeyError:
        raise KeyError(
            f"unknown robot {name!r}; known robots: {', '.join(sorted(ROBOTS))}"
        ) from None
    return builder()
