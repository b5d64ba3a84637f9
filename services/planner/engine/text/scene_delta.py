"""The world model's output as a change of the scene graph, not the whole graph.

A subgoal moves one object and the gripper; most of the ~15 lines of a scene-graph text stay
as they were. Writing the next node n_{k+1} in full costs the world model ~365 tokens per
child (Algorithm 1, line 6, for B x k children per iteration); writing only what changed,

    - <a line of n_k that is gone: a node line by its head, `small charger`>
    + <a line of n_{k+1} that is new>

costs ~60. The node itself is unchanged in meaning: `apply_delta(n_k, delta)` gives back
n_{k+1} exactly, for texts in `canonical` order (node lines, the gripper's first, then the
relations, each block sorted), which every node is put in before training and search.
"""

from __future__ import annotations

from shared.scene_text import node_name

_ADDED, _REMOVED = "+ ", "- "


def _is_node_line(line: str) -> bool:
    return " at (" in line


def _order(line: str) -> tuple[int, str]:
    if _is_node_line(line):
        return (0 if line.startswith("gripper") else 1, line)
    return (2, line)


def canonical(text: str) -> str:
    """The scene-graph text with its lines in the one order deltas are applied in (blank
    lines dropped). The simulator's `to_text` is already in this order, up to names that
    are prefixes of each other."""
    return "\n".join(sorted((ln for ln in text.splitlines() if ln.strip()), key=_order))


def _head(line: str) -> str:
    """A node line's name and state (`gripper open`, `small charger`): what it is of."""
    return line.split(" at (", 1)[0]


def scene_delta(parent: str, child: str) -> str:
    old = canonical(parent).splitlines()
    after = canonical(child).splitlines()
    heads = [_head(ln) for ln in old if _is_node_line(ln)]
    removed = []
    for line in old:
        if line in after:
            continue
        # a node line goes by its head when that names one line only (no coordinates)
        short = _is_node_line(line) and heads.count(_head(line)) == 1
        removed.append(_head(line) if short else line)
    added = [ln for ln in after if ln not in set(old)]
    return "\n".join([*(_REMOVED + ln for ln in removed), *(_ADDED + ln for ln in added)])


def apply_delta(parent: str, delta: str) -> str:
    """n_{k+1} from n_k and a (possibly model-written) delta: removals of lines that are not
    there and malformed lines are ignored, so any decoded text gives a well-formed node.

    The child keeps the parent's nodes, one line each, as every transition of both
    datasets does (a subgoal moves objects; it neither makes nor loses one): a new line of
    a node replaces that node's old line, whether or not the delta removed it (the last
    one written wins); a node removed and not written again keeps its old line; a new
    line of a node the parent lacks is dropped. Deltas of real transitions are unaffected
    (the exact round trip above); off its training scenes the world model had written a
    second gripper (`gripper closed` added, `gripper open` not removed) or a charger the
    scene does not hold, and the search planned on from those nodes."""
    lines = canonical(parent).splitlines()
    removed: set[str] = set()
    added: list[str] = []
    for line in delta.splitlines():
        if line.startswith(_REMOVED):
            removed.add(line[len(_REMOVED) :].strip())
        elif line.startswith(_ADDED) and line[len(_ADDED) :].strip():
            added.append(line[len(_ADDED) :].strip())
    moved = {name: ln for ln in added if (name := node_name(ln)) is not None}
    out = []
    for line in lines:
        name = node_name(line)
        if name is not None:
            out.append(moved.get(name, line))
        elif line not in removed:
            out.append(line)
    out += [ln for ln in added if node_name(ln) is None]  # the new relations
    return "\n".join(sorted(dict.fromkeys(out), key=_order))
