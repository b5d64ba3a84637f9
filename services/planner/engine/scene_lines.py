"""The node lines of a scene-graph text, `<name>[ <state>] at (u, v)[ box [x0 y0 x1 y1]]`
(the `to_text` form of sim/scene_graph), read one way for the grammar (which node a line is
of, and its state word) and for the position effects (where it is, and its box)."""

from __future__ import annotations

import re

NODE_STATES = ("open", "closed")  # the gripper's state word, written after its name
NODE_LINE = re.compile(r"^(?P<head>.+?) at \((?P<u>-?\d+), (?P<v>-?\d+)\)(?P<rest>.*)$")


def split_state(head: str) -> tuple[str, str | None]:
    """A node line's head as (name, state word): `gripper open` -> (`gripper`, `open`)."""
    name, _, state = head.rpartition(" ")
    return (name, state) if name and state in NODE_STATES else (head, None)
