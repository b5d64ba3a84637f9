"""Registry of robot builders; an unknown name fails with the list of known ones."""

from __future__ import annotations

from collections.abc import Callable

from sim.core.robots.base import RobotModel
from sim.core.robots.panda import build_panda

ROBOTS: dict[str, Callable[[], RobotModel]] = {"panda": build_panda}


def load_robot(name: str) -> RobotModel:
    try:
        builder = ROBOTS[name]
    except KeyError:
        raise KeyError(
            f"unknown robot {name!r}; known robots: {', '.join(sorted(ROBOTS))}"
        ) from None
    return builder()
