"""Scene-graph texts read as templates over a verb's arguments: a relation line with each
argument as its slot `{i}` (`{0} inside dock`), other entities as `{*}`, node states as
`{i} open`; and the reverse, a template filled and a scene rewritten to hold it. The
subgoal grammar (subgoal_grammar.py) learns and checks its rules in these terms.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

from shared.scene_text import (
    NODE_STATES,
    node_states,
    relation_lines,
    scene_entities,
)
from shared.scene_text import node_and_state as _node_and_state

REQUIRED_SHARE = 0.95
EFFECT_SHARE = 0.5
MIN_EXAMPLES = 10  # no precondition is learned for a verb seen fewer times
WILDCARD = "{*}"  # any other entity, in a forbidden template
_NUMBERED = re.compile(r"^(.*\S) (\d+)$")  # `strip socket 2`: a family and its number


def _name(name: str, in_template: bool = False) -> re.Pattern[str]:
    """`name` as a whole name in a line; `in_template`: also not inside a `{...}` slot."""
    edge = r"\w{}" if in_template else r"\w"
    return re.compile(rf"(?<![{edge}]){re.escape(name)}(?![{edge}])")


def _facts(scene: str) -> set[str]:
    """What a precondition is read against: the relation lines and the node states written
    as `gripper open`."""
    return relation_lines(scene) | {f"{n} {s}" for n, s in node_states(scene).items()}


def _state_templates(scene: str, args: tuple[str, ...]) -> set[str]:
    """The node states as templates: an argument's as `{i} open`, another node's as itself
    (`gripper closed`: no training grasp began with the gripper closed on something)."""
    return {
        f"{{{args.index(n)}}} {s}" if n in args else f"{n} {s}"
        for n, s in node_states(scene).items()
    }


def _templates(scene: str, args: tuple[str, ...], anyone: bool = False) -> set[str]:
    """The scene's relation lines that mention an argument, with the arguments as {i}; with
    `anyone`, also each such line with the other entities as {*} (`{*} inside {1}`: something
    is already in the socket)."""
    out = set()
    others = sorted(scene_entities(scene) - set(args), key=len, reverse=True) if anyone else []
    for line in relation_lines(scene):
        template = _slotted(line, args)
        if template == line:
            continue
        out.add(template)
        if not anyone:
            continue
        wild = _wild(template, others)
        out.add(wild)
        slots = [f"{{{i}}}" for i in range(len(args)) if f"{{{i}}}" in wild]
        if len(slots) > 1:  # `{0} inside {1}` also says `{*} inside {1}` and `{0} inside {*}`
            out.update(wild.replace(slot, WILDCARD) for slot in slots)
    out.discard(WILDCARD)
    return out


def _slotted(line: str, args: tuple[str, ...]) -> str:
    """`line` with each argument as its slot `{i}`, the longest name first."""
    for i in sorted(range(len(args)), key=lambda i: -len(args[i])):
        line = _name(args[i]).sub(f"{{{i}}}", line)
    return line


def _wild(line: str, names: Sequence[str]) -> str:
    """`line` with each of `names` (longest first) as {*}."""
    for name in names:
        line = _name(name, in_template=True).sub(WILDCARD, line)
    return line


def _conditions(scene: str, args: tuple[str, ...]) -> set[str]:
    """What a verb's preconditions are learned from and checked against: its relation
    templates (with `{*}`), the node states, and every relation with one of its entities as
    `{*}` (`gripper grasped {*}`: the gripper holds something, whatever the arguments;
    never so before a training grasp, so a grasp is refused while the gripper holds
    another charger, which the argument's own `gripper grasped {0}` did not say)."""
    anyone = {t for t in _line_templates(scene) if WILDCARD in t}
    return _templates(scene, args, anyone=True) | _state_templates(scene, args) | anyone


def _line_templates(scene: str) -> set[str]:
    """A scene's relation lines, except spatial order, each also with one of its entities
    as {*} (`small charger inside dock` -> `{*} inside dock`, `small charger inside {*}`)."""
    names = sorted(scene_entities(scene), key=len, reverse=True)
    out = set()
    for line in relation_lines(scene):
        if " left of " in line or " right of " in line:
            continue
        out.add(line)
        for name in names:
            wild = _wild(line, [name])
            if wild != line:
                out.add(wild)
    return out


def _goal_facts(scene: str) -> set[str]:
    return _facts(scene) | _line_templates(scene)


def _names_in(template: str, names: Iterable[str]) -> list[str]:
    return sorted(n for n in names if _name(n, in_template=True).search(template))


def _fill(template: str, args: tuple[str, ...]) -> str:
    for i, arg in enumerate(args):
        template = template.replace(f"{{{i}}}", arg)
    return template


def _effect_templates(scene: str, args: tuple[str, ...]) -> set[str]:
    """What an effect is learned from and checked against: the relation templates over the
    arguments and the node states, without `{*}` (an effect is about the arguments)."""
    return _templates(scene, args) | _state_templates(scene, args)


def _other_relations(scene: str, args: tuple[str, ...]) -> set[str]:
    """The relation lines that mention none of `args`, spatial order aside (it shifts with
    every move): what a verb that `keeps` them leaves as it was."""
    out = set()
    for line in relation_lines(scene):
        if " left of " in line or " right of " in line:
            continue
        if not any(_name(a).search(line) for a in args):
            out.add(line)
    return out


def _form(line: str, names: Iterable[str]) -> str:
    """A relation line with each node name as `{}` (`{} inside {}`, `{} on table`, `{} is
    closed`), longer names first (`strip socket 1` before `strip`)."""
    for name in sorted(names, key=len, reverse=True):
        line = _name(name).sub("{}", line)
    return line


def _unreadable(scene: str, forms: Sequence[str]) -> list[str]:
    """The relation lines of `scene` of no form of training (the world model also writes a
    bare `rectangular charger`, `{}`, which the executor would then wait to see)."""
    if not forms:  # a grammar from before forms were learned
        return []
    names = scene_entities(scene)
    return sorted(line for line in relation_lines(scene) if _form(line, names) not in forms)


def _about(scene: str, args: tuple[str, ...]) -> dict[str, str]:
    """The relation lines of `scene` that mention an argument -> their template, with the
    arguments as {i} and every other node as {*} (`{*} left of {0}`, `{0} on table`), so an
    unseen name reads as a seen one."""
    others = sorted(scene_entities(scene) - set(args), key=len, reverse=True)
    out = {}
    for line in relation_lines(scene):
        template = _slotted(line, args)
        if template != line:
            out[line] = _wild(template, others)
    return out


def _is_state(template: str) -> bool:
    """`gripper open`, `{0} closed`: a node's state word, not a relation line."""
    return any(template.endswith(f" {state}") for state in NODE_STATES) and not any(
        f" {state} " in template for state in NODE_STATES
    )


def _set_state(scene: str, node: str, state: str) -> str:
    """`scene` with `node`'s line written in `state` (`gripper open at ...` -> `gripper
    closed at ...`); unchanged when the node has no state word or is not there."""
    out = []
    for line in scene.splitlines():
        parsed = _node_and_state(line)
        if parsed is not None and parsed[0] == node and parsed[1] not in (None, state):
            line = f"{node} {state}{line[len(node) + len(parsed[1] or '') + 1 :]}"
        out.append(line)
    return "\n".join(out)
