"""Where an edge leaves the object it is about, learned from the training transitions, to
check the world model's positions as `SubgoalGrammar`'s effects check its relations.

System 1 aims at the first argument's centre in the predicted next node (the point the
object should end up at: services/controller/engine/features.py). Where the world model
writes it wrong, a plan right in every edge is carried out wrong. On the held-out plug
demonstrations, System 1 with the demonstrations' own next nodes finished 14 of 17 plans
and with the committed Full planner's written ones 2: the lifted charger of a grasp was
written 23-28 px from where grasps lift it (at times above another charger), while in
training every grasp lifted its charger by (-5, -38) px within 15 px.

So, per verb, the first argument's centre after the edge is learned as an offset from one
argument's centre before it (its anchor: the object itself for `grasp`, the socket for
`insert`; the one whose offsets spread least). Offsets are grouped from the most to the
least specific key: every argument's name (`round charger, strip socket 1`), the anchor's
name, any (`*`); a group needs `MIN_EXAMPLES` uses. Its tolerance is the largest deviation
from its median offset in training, so no training transition misses it, and a group is
used only where that is at most `MAX_SPREAD_PX` (a charger's width): where the motion
itself spreads wider (a rectangular charger into socket 0, a can put into the drawer), the
world model's word stands. The most specific group present decides.

The other objects are checked too, for the verbs that leave them where they were (`still`:
at least `STILL_SHARE` of the other objects' centres in their training uses moved at most
`STILL_PX`, and none beyond `MAX_SPREAD_PX`; the gripper aside, it moves with every edge),
with the largest move of training as the tolerance (plug insertion's insert: 14 px, a
neighbour nudged in its socket). Both plug verbs and drawer
packing's `grasp` and `push` do; `close` does not (a can in the drawer moves with it). The
world model had written a grasp's child with another charger lifted off the dock too, and
the next child of the chain was predicted from that one. A repaired child gets such an
object's line back as it was in the parent. All of it is learned from the transitions
that did not enter failure, like the relation effects.
"""

from __future__ import annotations

import re
import statistics
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from shared.scene_text import NODE_LINE, split_state

MAX_SPREAD_PX = 16
MIN_EXAMPLES = 10  # as the grammar's: nothing is learned from fewer uses
STILL_PX = 2
STILL_SHARE = 0.95  # the grammar's REQUIRED_SHARE
ANY = "*"
_WELL_FORMED = re.compile(r"^(?: box \[(-?\d+) (-?\d+) (-?\d+) (-?\d+)\])?$")

Point = tuple[int, int]


def _name(head: str) -> str:
    return split_state(head)[0]


def _nodes(scene: str) -> dict[str, re.Match[str]]:
    """Node name -> its (first) node line of a scene-graph text, parsed."""
    out: dict[str, re.Match[str]] = {}
    for line in scene.splitlines():
        match = NODE_LINE.match(line.strip())
        if match:
            out.setdefault(_name(match["head"]), match)
    return out


def centres(scene: str) -> dict[str, Point]:
    """Node name -> pixel centre."""
    return {name: (int(m["u"]), int(m["v"])) for name, m in _nodes(scene).items()}


def _box_in(rest: str) -> tuple[int, int, int, int] | None:
    """A node line's box, or None where what follows its centre is not one well-formed box
    (the world model also writes broken lines: `at (203, 96) box [202 86) box [ left of`)."""
    match = _WELL_FORMED.match(rest)
    if match is None or match[1] is None:
        return None
    x0, y0, x1, y1 = (int(g) for g in match.groups())
    return x0, y0, x1, y1


def _moved(scene: str, name: str, to: Point, parent: str) -> str:
    """`scene` with `name`'s node line at `to`, its box moved with it (the size kept; from
    `parent`'s line where the written one is broken)."""
    old = _nodes(parent)
    lines = []
    for line in scene.splitlines():
        match = NODE_LINE.match(line.strip())
        if match and _name(match["head"]) == name:
            at, box = (int(match["u"]), int(match["v"])), _box_in(match["rest"])
            if box is None and name in old:
                before = old[name]
                at, box = (int(before["u"]), int(before["v"])), _box_in(before["rest"])
            line = f"{match['head']} at ({to[0]}, {to[1]})"
            if box is not None:
                du, dv = to[0] - at[0], to[1] - at[1]
                line += f" box [{box[0] + du} {box[1] + dv} {box[2] + du} {box[3] + dv}]"
        lines.append(line)
    return "\n".join(lines)


def _broken(scene: str, name: str) -> bool:
    """Whether `name`'s node line is written with something other than a box after it."""
    match = _nodes(scene).get(name)
    return match is not None and _WELL_FORMED.match(match["rest"]) is None


@dataclass(frozen=True)
class Move:
    offset: Point  # median (du, dv) of the first argument's centre after, from the anchor's
    tolerance: int  # px: the largest deviation from it in training (larger axis)
    examples: int

    @property
    def usable(self) -> bool:
        return self.tolerance <= MAX_SPREAD_PX


def _distance(a: Point, b: Point) -> int:
    return max(abs(a[0] - b[0]), abs(a[1] - b[1]))


def _others(now: dict[str, Point], args: Sequence[str]) -> list[str]:
    """The nodes an edge is not about, the gripper aside (it moves with every edge)."""
    return [name for name in now if name not in args and name != "gripper"]


def _line_name(line: str) -> str | None:
    match = NODE_LINE.match(line.strip())
    return _name(match["head"]) if match else None


def _fit(offsets: Sequence[Point]) -> Move:
    median = (
        round(statistics.median(d[0] for d in offsets)),
        round(statistics.median(d[1] for d in offsets)),
    )
    spread = max(max(abs(u - median[0]), abs(v - median[1])) for u, v in offsets)
    return Move(median, spread, len(offsets))


def _keys(args: Sequence[str], anchor: int) -> list[str]:
    """From the most specific group to the least."""
    return list(dict.fromkeys([", ".join(args), args[anchor], ANY]))


@dataclass
class PositionEffects:
    anchors: dict[str, int] = field(default_factory=dict)  # verb -> its anchor argument
    moves: dict[str, dict[str, Move]] = field(default_factory=dict)  # verb -> key -> Move
    still: dict[str, int] = field(default_factory=dict)  # verbs leaving the others be: px

    @classmethod
    def learn(cls, uses: Iterable[tuple[str, tuple[str, ...], str, str]]) -> PositionEffects:
        """From (verb, arguments, scene before, scene after) of the uses that did not fail."""
        # verb -> anchor -> key -> offsets
        offsets: dict[str, dict[int, dict[str, list[Point]]]] = {}
        others: dict[str, list[int]] = {}  # per other object: how far it moved
        for verb, args, before, after in uses:
            if not args:
                continue
            now, then = centres(before), centres(after)
            others.setdefault(verb, []).extend(
                _distance(now[name], then[name]) for name in _others(now, args) if name in then
            )
            if args[0] not in then:
                continue
            for anchor, name in enumerate(args):
                if name not in now:
                    continue
                d = (then[args[0]][0] - now[name][0], then[args[0]][1] - now[name][1])
                groups = offsets.setdefault(verb, {}).setdefault(anchor, {})
                for key in _keys(args, anchor):
                    groups.setdefault(key, []).append(d)
        anchors: dict[str, int] = {}
        moves: dict[str, dict[str, Move]] = {}
        for verb, by_anchor in sorted(offsets.items()):
            fitted = {
                anchor: {k: _fit(v) for k, v in groups.items() if len(v) >= MIN_EXAMPLES}
                for anchor, groups in by_anchor.items()
            }
            candidates = [a for a, groups in fitted.items() if ANY in groups]
            if not candidates:
                continue
            best = min(candidates, key=lambda a: (fitted[a][ANY].tolerance, a))
            anchors[verb], moves[verb] = best, dict(sorted(fitted[best].items()))
        still = {
            verb: max(moved)
            for verb, moved in sorted(others.items())
            if len(moved) >= MIN_EXAMPLES
            and sum(d <= STILL_PX for d in moved) >= STILL_SHARE * len(moved)
            and max(moved) <= MAX_SPREAD_PX
        }
        return cls(anchors, moves, still)

    def expected(self, verb: str, args: Sequence[str], parent: str) -> tuple[Point, Move] | None:
        """Where `verb(args)` from `parent` leaves its first argument, and the group that says
        so; None where nothing usable was learned or the anchor is not in `parent`."""
        anchor = self.anchors.get(verb)
        if anchor is None or anchor >= len(args):
            return None
        groups = self.moves[verb]
        move = next((groups[k] for k in _keys(args, anchor) if k in groups), None)
        at = centres(parent).get(args[anchor])
        if move is None or not move.usable or at is None:
            return None
        return (at[0] + move.offset[0], at[1] + move.offset[1]), move

    def _misplaced(self, verb: str, args: Sequence[str], parent: str, child: str) -> bool:
        found = self.expected(verb, args, parent)
        written = centres(child).get(args[0]) if args else None
        return (
            found is not None
            and written is not None
            and (_distance(written, found[0]) > found[1].tolerance or _broken(child, args[0]))
        )

    def _strayed(self, verb: str, args: Sequence[str], parent: str, child: str) -> list[str]:
        """The other objects `child` moves, for a verb that leaves them be."""
        if verb not in self.still:
            return []
        now, then = centres(parent), centres(child)
        return [
            name
            for name in _others(now, args)
            if name in then and _distance(now[name], then[name]) > self.still[verb]
        ]

    def errors(self, verb: str, args: Sequence[str], parent: str, child: str) -> list[str]:
        out = []
        if self._misplaced(verb, args, parent, child):
            found = self.expected(verb, args, parent)
            assert found is not None  # _misplaced found it
            (u, v), move = found
            written = centres(child)[args[0]]
            if _distance(written, (u, v)) > move.tolerance:
                out.append(
                    f"moved {args[0]!r} to {written}, learned ({u}, {v}) within {move.tolerance} px"
                )
            else:  # near its place, but what follows the centre is not a box
                out.append(f"broken line of {args[0]!r}")
        now, then = centres(parent), centres(child)
        out += [
            f"moved {name!r} from {now[name]} to {then[name]}"
            for name in self._strayed(verb, args, parent, child)
        ]
        return out

    def apply(self, verb: str, args: Sequence[str], parent: str, child: str) -> str:
        """`child` with the first argument at its learned place where the world model wrote
        it beyond the tolerance, and the other objects it moved back as in `parent`, for a
        verb that leaves them be; as written otherwise."""
        strayed = set(self._strayed(verb, args, parent, child))
        if strayed:
            before = {name: m.string for name, m in _nodes(parent).items()}
            lines = child.splitlines()
            child = "\n".join(
                before[name] if (name := _line_name(line)) in strayed else line for line in lines
            )
        if self._misplaced(verb, args, parent, child):
            found = self.expected(verb, args, parent)
            assert found is not None
            child = _moved(child, args[0], found[0], parent)
        return child

    def to_json(self) -> dict[str, Any]:
        moves = {
            verb: {
                "anchor": self.anchors[verb],
                "moves": {
                    k: {"offset": list(m.offset), "tolerance": m.tolerance, "examples": m.examples}
                    for k, m in groups.items()
                },
            }
            for verb, groups in self.moves.items()
        }
        return {"verbs": moves, "still": self.still}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> PositionEffects:
        verbs = data.get("verbs", {})
        anchors = {str(verb): int(entry["anchor"]) for verb, entry in verbs.items()}
        moves = {
            str(verb): {
                str(k): Move(
                    (int(m["offset"][0]), int(m["offset"][1])),
                    int(m["tolerance"]),
                    int(m["examples"]),
                )
                for k, m in entry["moves"].items()
            }
            for verb, entry in verbs.items()
        }
        still = {str(verb): int(px) for verb, px in data.get("still", {}).items()}
        return cls(anchors, moves, still)
