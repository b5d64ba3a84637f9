"""The text forms that cross services: a subgoal edge and a scene-graph text.

The simulator writes both (`sim.core.scene_graph`'s `to_text`), the planner reads and writes
them (its grammar checks proposals; its world model predicts the next scene), and System 1
is conditioned on them. This module is their one reader.

- A subgoal edge is `verb(arg, ...)` (`insert(small charger, strip socket 0)`), or the
  seed's terminal `<done>` (section 3.4.3: "terminal in G (e_k = <done>)").
- A scene-graph text holds one node line per node, `<name>[ <state>] at (u, v)[ box [x0 y0
  x1 y1]]` (a pixel centre in the task camera's image, and a box for objects and fixtures),
  then one relation line per relation (`small charger inside dock`, `gripper grasped box`).

Edges are read two ways: `parse_edge` strictly (None unless the text is exactly of the
form: the planner's grammar refuses anything else) and `read_subgoal` leniently (System 1
encodes any text it is given: an unknown shape is a bare verb with no arguments).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

DONE_EDGE = "<done>"
NODE_STATES = ("open", "closed")  # the gripper's state word, written after its name
NODE_LINE = re.compile(r"^(?P<head>.+?) at \((?P<u>-?\d+), (?P<v>-?\d+)\)(?P<rest>.*)$")
_FORM = re.compile(r"^([A-Za-z_]+)\((.*)\)$")
_LENIENT_FORM = re.compile(r"^\s*([A-Za-z_][\w ]*?)\s*\((.*)\)\s*$")


def parse_edge(edge: str) -> tuple[str, tuple[str, ...]] | None:
    """`verb(a, b)` -> ("verb", ("a", "b")); None when it is not of that shape."""
    match = _FORM.match(edge.strip())
    if match is None:
        return None
    verb, inside = match.groups()
    args = tuple(a.strip() for a in inside.split(",")) if inside.strip() else ()
    if any(not a for a in args):
        return None
    return verb, args


def written_edge(verb: str, args: tuple[str, ...] | list[str]) -> str:
    return f"{verb}({', '.join(args)})"


def canonical_edge(edge: str) -> str:
    """The edge as the simulator writes it (`verb(a, b)`): a language model can spell one
    subgoal with stray spaces (`insert( small charger, ...)`). Other text is kept, stripped."""
    parsed = parse_edge(edge)
    if parsed is None:
        return edge.strip()
    return written_edge(*parsed)


@dataclass(frozen=True)
class Subgoal:
    verb: str
    args: tuple[str, ...]


def read_subgoal(text: str) -> Subgoal:
    """`insert(small charger, strip socket 0)` -> Subgoal("insert", ("small charger", ...)),
    lower-cased. A text that is not of that form is a bare verb with no arguments."""
    match = _LENIENT_FORM.match(text)
    if not match:
        return Subgoal(text.strip().lower(), ())
    args = tuple(a.strip().lower() for a in match.group(2).split(",") if a.strip())
    return Subgoal(match.group(1).strip().lower(), args)


def split_state(head: str) -> tuple[str, str | None]:
    """A node line's head as (name, state word): `gripper open` -> (`gripper`, `open`)."""
    name, _, state = head.rpartition(" ")
    return (name, state) if name and state in NODE_STATES else (head, None)


def node_and_state(line: str) -> tuple[str, str | None] | None:
    """A node line's node and its state word (`gripper open at ...` -> (`gripper`,
    `open`)); None for a relation line."""
    match = NODE_LINE.match(line)
    return None if match is None else split_state(match["head"])


def node_name(line: str) -> str | None:
    """The node a node line is of, without its state word; None for a relation line."""
    parsed = node_and_state(line)
    return parsed[0] if parsed is not None else None


def scene_entities(scene: str) -> frozenset[str]:
    """The node names of a scene-graph text."""
    return frozenset(n for n in map(node_name, scene.splitlines()) if n is not None)


def node_states(scene: str) -> dict[str, str]:
    """The nodes written with a state word (`gripper open at ...`): name -> state."""
    parsed = (node_and_state(line) for line in scene.splitlines())
    return {p[0]: p[1] for p in parsed if p is not None and p[1] is not None}


def relation_lines(scene: str) -> set[str]:
    """The relation lines of a scene-graph text, as written (stripped)."""
    return {ln.strip() for ln in scene.splitlines() if ln.strip() and not NODE_LINE.match(ln)}


def normalized_relation_lines(scene: str) -> set[str]:
    """The relation lines with their spacing collapsed and lower-cased: what System 1
    compares between a predicted and an observed scene."""
    return {
        " ".join(line.split()).lower()
        for line in scene.splitlines()
        if line.strip() and not NODE_LINE.match(line.strip())
    }


def node_centers(scene: str) -> dict[str, tuple[int, int]]:
    """Entity name -> pixel centre, lower-cased, from the node lines. A line's head may end
    in a state word (`gripper open`): both the head and the bare name are keyed."""
    centers: dict[str, tuple[int, int]] = {}
    for line in scene.splitlines():
        match = NODE_LINE.match(line.strip())
        if not match:
            continue
        head = match.group("head").strip().lower()
        uv = (int(match.group("u")), int(match.group("v")))
        centers[head] = uv
        name, _, state = head.rpartition(" ")
        if name and state in NODE_STATES:
            centers.setdefault(name, uv)
    return centers


def boxed_node_centers(scene: str) -> dict[str, tuple[int, int]]:
    """Like `node_centers`, for the nodes seen with a box (objects, and fixtures such as a
    drawer; not points such as a socket)."""
    return node_centers("\n".join(line for line in scene.splitlines() if " box [" in line))
