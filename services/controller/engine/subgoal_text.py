"""Reading the texts System 1 is conditioned on: a subgoal edge `verb(arg, arg)` and the
scene-graph text form (one `name[ state] at (u, v)[ box ...]` line per node, then relations),
whether the graph is the simulator's or the planner's predicted next node."""

from __future__ import annotations

import re
import zlib
from dataclasses import dataclass

import numpy as np

_EDGE = re.compile(r"^\s*([A-Za-z_][\w ]*?)\s*\((.*)\)\s*$")
_NODE_LINE = re.compile(r"^(?P<head>.+?) at \((?P<u>-?\d+), (?P<v>-?\d+)\)")
_WORD = re.compile(r"[a-z]+|\d+")
_NODE_STATES = ("open", "closed")  # the gripper's state word, written after its name


@dataclass(frozen=True)
class Subgoal:
    verb: str
    args: tuple[str, ...]


def parse_edge(text: str) -> Subgoal:
    """`insert(small charger, strip socket 0)` -> Subgoal("insert", ("small charger", ...)).
    A text that is not of that form is a bare verb with no arguments."""
    match = _EDGE.match(text)
    if not match:
        return Subgoal(text.strip().lower(), ())
    args = tuple(a.strip().lower() for a in match.group(2).split(",") if a.strip())
    return Subgoal(match.group(1).strip().lower(), args)


def node_centers(scene: str) -> dict[str, tuple[int, int]]:
    """Entity name -> pixel centre, from the node lines of a scene-graph text. A line's head
    is the name, possibly followed by a state word (`gripper open`): both forms are keyed."""
    centers: dict[str, tuple[int, int]] = {}
    for line in scene.splitlines():
        match = _NODE_LINE.match(line.strip())
        if not match:
            continue
        head = match.group("head").strip().lower()
        uv = (int(match.group("u")), int(match.group("v")))
        centers[head] = uv
        name, _, state = head.rpartition(" ")
        if name and state in _NODE_STATES:
            centers.setdefault(name, uv)
    return centers


def boxed_node_centers(scene: str) -> dict[str, tuple[int, int]]:
    """Like `node_centers`, for the nodes seen with a box (objects, and fixtures such as a
    drawer; not points such as a socket)."""
    return node_centers("\n".join(line for line in scene.splitlines() if " box [" in line))


def stable_hash(word: str) -> int:
    return zlib.crc32(word.encode())


def hashed_words(text: str, dim: int) -> np.ndarray:
    """Feature hashing of the words and numbers of `text` (signed, L2-normalised): no
    vocabulary to ship, and an edge or instruction never seen in training still encodes."""
    out = np.zeros(dim, dtype=np.float32)
    for word in _WORD.findall(text.lower()):
        h = stable_hash(word)
        out[h % dim] += 1.0 if (h >> 16) & 1 else -1.0
    norm = float(np.linalg.norm(out))
    return out / norm if norm > 0 else out


def relation_lines(scene: str) -> set[str]:
    """The relation lines of a scene-graph text (node lines are the ones with ` at (`)."""
    return {
        " ".join(line.split()).lower()
        for line in scene.splitlines()
        if line.strip() and not _NODE_LINE.match(line.strip())
    }


@dataclass(frozen=True)
class EdgeEffects:
    """What an edge changes about the object it acts on, between the node it starts from and
    the (predicted) next node: relations it makes true and ones it makes false. Spatial order
    (`left of`) is left out: it shifts with every move and says nothing about the subgoal."""

    added: frozenset[str]
    removed: frozenset[str]

    def hold_in(self, scene: str) -> bool:
        now = relation_lines(scene)
        return self.added <= now and not (self.removed & now)


def edge_effects(edge: str, node: str, next_node: str) -> EdgeEffects:
    args = parse_edge(edge).args
    if not args or not next_node.strip():
        return EdgeEffects(frozenset(), frozenset())
    subject = args[0]

    def about(lines: set[str]) -> frozenset[str]:
        return frozenset(
            line
            for line in lines
            if " left of " not in line and re.search(rf"(^| ){re.escape(subject)}( |$)", line)
        )

    before, after = about(relation_lines(node)), about(relation_lines(next_node))
    return EdgeEffects(after - before, before - after)
