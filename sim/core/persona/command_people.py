"""The `people` field of a persona-stage command, checked before anything runs.

A map from a track id (an integer, as a string: JSON's keys are strings) to that person's
17 x 3 COCO-17 keypoints in the robot frame (metres). A bad map is refused whole, naming
the field, and the session stays as it was (close code 1007 on the stream).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sim.core.commands import CommandRefused
from sim.core.people.skeleton import JOINTS
from sim.core.persona.people import MAX_PEOPLE

REACH_M = 50.0  # keypoints further than this from the robot are not people in its room


def _track_id(key: Any) -> str:
    if isinstance(key, bytes):
        key = key.decode(errors="replace")
    if isinstance(key, bool) or not isinstance(key, str | int):
        raise CommandRefused(f"people keys must be track ids (integers); got {key!r}")
    try:
        return str(int(key))
    except ValueError:
        raise CommandRefused(f"people keys must be track ids (integers); got {key!r}") from None


def parse_people(raw: Any) -> dict[str, np.ndarray]:
    """Track id -> (17, 3) float64 keypoints; `CommandRefused` says what is wrong."""
    if not isinstance(raw, Mapping):
        raise CommandRefused("people must be a map of track id -> 17 x 3 keypoints")
    if len(raw) > MAX_PEOPLE:
        raise CommandRefused(f"people holds {len(raw)} people; at most {MAX_PEOPLE}")
    people: dict[str, np.ndarray] = {}
    for key, value in raw.items():
        track = _track_id(key)
        try:
            points = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise CommandRefused(f"people[{track!r}] must be {JOINTS} x 3 numbers") from None
        if points.shape != (JOINTS, 3):
            raise CommandRefused(
                f"people[{track!r}] must have shape ({JOINTS}, 3); got {points.shape}"
            )
        if not np.isfinite(points).all():
            raise CommandRefused(f"people[{track!r}] contains NaN or infinite values")
        if np.abs(points).max() > REACH_M:
            raise CommandRefused(f"people[{track!r}] lies beyond {REACH_M:g} m of the robot")
        if track in people:
            raise CommandRefused(f"people names track {track!r} twice")
        people[track] = points
    return people
