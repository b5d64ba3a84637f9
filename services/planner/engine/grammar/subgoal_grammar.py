"""Syntactic and scene-graph consistency of proposed edges (section 3.4.3: candidates are
"filtered with syntactic templates and scene-graph consistency checks (e.g., whether
referenced objects exist in the current graph)").

A subgoal is `verb(arg, ...)` (App. B.0.2's Grasp-x, Insert-x in y, Pick-x, Push-x, Put-y on
drawer, Close drawer, as the simulator labels them: `grasp(small charger)`,
`insert(small charger, strip socket 0)`, `place(box, table)`), or the seed's `<done>`.
The seed does not list its templates; here they are learned from the training edges, so the
same code serves any task: a form is a verb with its number of arguments, and an argument
must name a node of the *current* scene graph, except the constants seen in training at that
position that were not nodes of their scene (e.g. `table`, which the graphs only mention in
relations such as "spam can on table").

Preconditions are learned the same way, as relation templates over a verb's arguments
(`gripper grasped {0}`, `{0} inside dock`), node states (`gripper open`) and relations of
any entity (`gripper grasped {*}`): a template true in at least `REQUIRED_SHARE` of the
scenes a verb was taken from is required (never one with `{*}`), and one that the verb makes
true (in at least `EFFECT_SHARE` of the scenes it led to) but that never held before it is
forbidden. A forbidden template may also stand for any other entity (`{*} inside {1}`: the
socket already holds something; no charger was ever inserted into a full one). So the search
does not propose inserting a charger the gripper does not hold, into a socket already
taken, or grasping one while holding another, without a line of task-specific code.

Order is learned the same way: where an argument names one of a numbered family of nodes
(`strip socket 0`, `strip socket 1`, ...) and at least `REQUIRED_SHARE` of a verb's training
uses took the lowest-numbered one its forbidden templates allowed, a proposal that skips a
lower allowed one is refused (plug insertion: every training `insert` filled the lowest
free socket, "from right to left"; a retrained planner had started at socket 1).

Fixed arguments are learned the same way: an argument position that held one and the same
name in every training use of its verb (at least `MIN_EXAMPLES` of them) must hold it
(`close(drawer)`, `put(x, drawer)`: a drawer planner had proposed `close(spam can)`, which
every other check let through, since the can is a node of its scene). A position that held
two names or more is left open, so an object never seen in training (`pick(bottle)`) still
passes.

Argument roles are learned the same way: a node found in every training scene (the
gripper, the dock, a socket of every strip) that a verb never took at a position is refused
there (`insert(small charger, gripper)`, `grasp(dock)`: `never`). Names that come and go
between scenes (the objects) are left open, so an unseen object still passes. The search
enumerates the edges the filter allows (`consistent_edges`) when the LM's own proposals
fail it, and without this a fixture would be proposed in every role.

Families are learned the same way: an argument position that held a member of one
numbered family in every training use of its verb (`insert`'s socket: `strip socket N`)
must hold one (`family`); a filled search had planned `insert(small charger, round
charger)`, a node of the scene that every other check let through.

`<done>` also needs what held at the end of at least `REQUIRED_SHARE` of the successful
training episodes (`done_requires`: plug insertion's `gripper open`, `{*} inside strip
socket 1`), checked where the scene has every node such a template names: a filled search
had ended plans holding the last charger, `grasp(rectangular charger)` then `<done>`.

`<done>` is also refused while the scene shows what held at the start of most training
episodes and at the end of none of the successful ones (`done_forbids`: plug insertion's
`{*} inside dock`, a charger still in its dock): a Full planner had ended 11 of its 28
complete seen plans with a charger left over, since the length check below only knows the
shortest episode (2 chargers). Spatial order (`left of`) is left out, as it shifts with every move.

Effects are learned the same way, to check the world model rather than the LM: a template
over a verb's arguments (no `{*}`) true after at least `REQUIRED_SHARE` of its training uses
is an effect it adds (`insert`: `{0} inside {1}`, `gripper open`), and one true before at
least `REQUIRED_SHARE` of them and after at most `1 - REQUIRED_SHARE` an effect it clears
(`grasp`: `{0} inside dock`). A verb whose uses left every relation of the other objects
as it was (spatial order aside) in at least that share keeps them (`keeps`: every verb of
both tasks, in every use that did not fail; a failed insert knocked a charger out of its
socket). They are learned from the uses that did not enter failure. `effect_errors` says
where a predicted child misses them and `with_effects` rewrites it to hold them
(tree_search.py, `SearchParams.effects`): off its training scenes the world model had
written an insert's child without the charger in its socket, and a grasp's child without
another charger in the dock, and the search then planned the same insert again, or ended
a plan with a charger left over.

`<done>` is learned the same way, as a length: no plan in training reached its goal in
fewer edges than its shortest successful episode (`shortest_plan`), so `<done>` after fewer
edges from the episode's start is refused. Without it, a search whose only consistent
proposal at the root was `<done>` (the LM cannot write an object's name it never saw)
answered with an empty plan reported complete; now it has no plan to report.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from services.planner.engine.grammar.position_effects import PositionEffects
from shared.scene_text import (
    DONE_EDGE,
    NODE_STATES,
    node_states,
    parse_edge,
    relation_lines,
    scene_entities,
)
from shared.scene_text import node_and_state as _node_and_state
from shared.scene_text import written_edge as _written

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


def _lowest_allowed(
    forbidden: Sequence[str], scene: str, args: tuple[str, ...], position: int
) -> str | None:
    """The lowest-numbered node of `args[position]`'s family (`strip socket 0` for `strip
    socket 2`) that the forbidden templates allow in its place; None when the argument is
    not numbered or its family has fewer than two nodes in the scene."""
    match = _NUMBERED.match(args[position])
    if match is None:
        return None
    family = []
    for name in scene_entities(scene):
        other = _NUMBERED.match(name)
        if other is not None and other.group(1) == match.group(1):
            family.append((int(other.group(2)), name))
    if len(family) < 2:
        return None
    for _, name in sorted(family):
        trial = (*args[:position], name, *args[position + 1 :])
        holding = _templates(scene, trial, anyone=True)
        if not any(t in holding for t in forbidden):
            return name
    return None


def _ordered_positions(
    uses: Sequence[tuple[tuple[str, ...], str]], arity: int, forbidden: Sequence[str]
) -> list[int]:
    """The argument positions where at least `REQUIRED_SHARE` of a verb's training uses
    (args, scene) with a numbered family took its lowest allowed member."""
    if len(uses) < MIN_EXAMPLES:
        return []
    positions = []
    for position in range(arity):
        lowest = [
            (args[position], _lowest_allowed(forbidden, scene, args, position))
            for args, scene in uses
        ]
        numbered = [(arg, low) for arg, low in lowest if low is not None]
        kept = sum(arg == low for arg, low in numbered)
        if len(numbered) >= MIN_EXAMPLES and kept >= REQUIRED_SHARE * len(numbered):
            positions.append(position)
    return positions


def _fixed(uses: Sequence[tuple[tuple[str, ...], str]]) -> dict[int, str]:
    """Position -> name, where every one of a verb's training uses (args, scene) held that
    one name there."""
    if len(uses) < MIN_EXAMPLES:
        return {}
    out = {}
    for position in range(len(uses[0][0])):
        names = {args[position] for args, _ in uses}
        if len(names) == 1:
            out[position] = names.pop()
    return out


def _never(uses: Sequence[tuple[tuple[str, ...], str]], fixtures: set[str]) -> list[list[str]]:
    """Per argument position, the fixtures a verb's training uses (args, scene) never held
    there (none where it was used fewer than `MIN_EXAMPLES` times)."""
    if len(uses) < MIN_EXAMPLES:
        return []
    return [
        sorted(fixtures - {args[position] for args, _ in uses})
        for position in range(len(uses[0][0]))
    ]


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


def _done_forbidden(starts: Sequence[str], goals: Sequence[str]) -> list[str]:
    """Templates true in at least `EFFECT_SHARE` of the episodes' first scenes and in none of
    the successful episodes' last ones (at least `MIN_EXAMPLES` of them)."""
    if len(goals) < MIN_EXAMPLES or not starts:
        return []
    at_start = [_line_templates(s) for s in starts]
    at_goal = set().union(*(_line_templates(g) for g in goals))
    candidates = set().union(*at_start) - at_goal
    return sorted(
        t for t in candidates if sum(t in s for s in at_start) >= EFFECT_SHARE * len(starts)
    )


def _effects(
    moves: dict[str, list[tuple[set[str], set[str]]]],
) -> tuple[dict[str, list[str]], dict[str, list[str]]]:
    """Per verb (seen at least `MIN_EXAMPLES` times with its next scene), the templates true
    after at least `REQUIRED_SHARE` of its uses, and those true before at least that share
    and after at most `1 - REQUIRED_SHARE` of them."""
    adds: dict[str, list[str]] = {}
    clears: dict[str, list[str]] = {}
    for verb, pairs in moves.items():
        if len(pairs) < MIN_EXAMPLES:
            continue
        need = REQUIRED_SHARE * len(pairs)
        after = set().union(*(a for _, a in pairs))
        before = set().union(*(b for b, _ in pairs))
        if added := sorted(t for t in after if sum(t in a for _, a in pairs) >= need):
            adds[verb] = added
        cleared = sorted(
            t
            for t in before
            if sum(t in b for b, _ in pairs) >= need
            and sum(t in a for _, a in pairs) <= (1.0 - REQUIRED_SHARE) * len(pairs)
            and not _is_state(t)  # a state is cleared by the one it is replaced with
        )
        if cleared:
            clears[verb] = cleared
    return adds, clears


def _families(uses: Sequence[tuple[tuple[str, ...], str]]) -> dict[int, str]:
    """Position -> family, where every one of a verb's training uses held a member of that
    one numbered family there (`strip socket` for `strip socket 0`, `strip socket 2`)."""
    if len(uses) < MIN_EXAMPLES:
        return {}
    out = {}
    for position in range(len(uses[0][0])):
        matches = [_NUMBERED.match(args[position]) for args, _ in uses]
        families = {m.group(1) if m is not None else None for m in matches}
        if len(families) == 1 and (family := families.pop()) is not None:
            out[position] = family
    return out


def _goal_facts(scene: str) -> set[str]:
    return _facts(scene) | _line_templates(scene)


def _names_in(template: str, names: Iterable[str]) -> list[str]:
    return sorted(n for n in names if _name(n, in_template=True).search(template))


def _done_required(goals: Sequence[str]) -> list[tuple[str, list[str]]]:
    """(template, the nodes it names) for the facts and relation templates true in at
    least `REQUIRED_SHARE` of the successful episodes' last scenes (at least
    `MIN_EXAMPLES` of them)."""
    if len(goals) < MIN_EXAMPLES:
        return []
    per_goal = [_goal_facts(g) for g in goals]
    names = set().union(*(scene_entities(g) for g in goals))
    held = set().union(*per_goal)
    return [
        (t, _names_in(t, names))
        for t in sorted(held)
        if sum(t in f for f in per_goal) >= REQUIRED_SHARE * len(goals)
    ]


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


@dataclass
class SubgoalGrammar:
    """Known forms `verb -> arity`, per verb and argument position the constants, and per
    verb the learned required and forbidden relation templates, the positions filled
    lowest first and the positions that always held one name."""

    forms: dict[str, int] = field(default_factory=dict)
    constants: dict[str, list[list[str]]] = field(default_factory=dict)
    requires: dict[str, list[str]] = field(default_factory=dict)
    forbids: dict[str, list[str]] = field(default_factory=dict)
    shortest_plan: int = 0  # edges before <done>, at least
    ordered: dict[str, list[int]] = field(default_factory=dict)  # positions filled lowest first
    fixed: dict[str, dict[int, str]] = field(default_factory=dict)  # position -> its one name
    done_forbids: list[str] = field(default_factory=list)  # never so at a successful end
    never: dict[str, list[list[str]]] = field(default_factory=dict)  # fixtures not in a role
    adds: dict[str, list[str]] = field(default_factory=dict)  # true after a verb
    clears: dict[str, list[str]] = field(default_factory=dict)  # true before it, not after
    keeps: list[str] = field(default_factory=list)  # verbs that leave the others' relations
    family: dict[str, dict[int, str]] = field(default_factory=dict)  # position -> `strip socket`
    # what held at (almost) every successful end, with the nodes each template names
    done_requires: list[tuple[str, list[str]]] = field(default_factory=list)
    # where each verb leaves its first argument (position_effects.py)
    positions: PositionEffects = field(default_factory=PositionEffects)
    # the form of every relation line of training (`{} inside {}`, `{} is closed`)
    relation_forms: list[str] = field(default_factory=list)
    # per verb, the relations of its arguments true after any use that did not fail
    results: dict[str, list[str]] = field(default_factory=dict)

    @classmethod
    def from_examples(
        cls,
        examples: Iterable[tuple[str, str] | tuple[str, str, str] | tuple[str, str, str, bool]],
        shortest_plan: int = 0,
        starts: Sequence[str] = (),
        goals: Sequence[str] = (),
    ) -> SubgoalGrammar:
        """Learn from (edge, scene it left[, scene it led to[, whether it entered
        failure]]) of the training set, the fewest edges of its successful episodes, and
        its episodes' first scenes and its successful episodes' last ones. Effects are
        learned from the edges that did not fail: a failed insert left its charger out."""
        forms: dict[str, int] = {}
        constants: dict[str, list[set[str]]] = {}
        before: dict[str, list[set[str]]] = {}
        after: dict[str, list[set[str]]] = {}
        uses: dict[str, list[tuple[tuple[str, ...], str]]] = {}
        moves: dict[str, list[tuple[set[str], set[str]]]] = {}  # effect templates before, after
        placed: list[tuple[str, tuple[str, ...], str, str]] = []  # for the positions' effects
        relation_forms: set[str] = set()
        outcomes: dict[str, list[set[str]]] = {}  # what the uses that did not fail left
        frames: dict[str, list[bool]] = {}  # whether a use left the others' relations
        fixtures: set[str] | None = None  # the nodes of every training scene
        for example in examples:
            edge, scene = example[0], example[1]
            for text in example[1:3]:
                if isinstance(text, str):
                    nodes = scene_entities(text)
                    relation_forms.update(_form(ln, nodes) for ln in relation_lines(text))
            fixtures = set(scene_entities(scene)) if fixtures is None else fixtures
            fixtures &= scene_entities(scene)
            if edge == DONE_EDGE:
                continue
            parsed = parse_edge(edge)
            if parsed is None:
                raise ValueError(f"training edge {edge!r} is not of the form verb(arg, ...)")
            verb, args = parsed
            if forms.setdefault(verb, len(args)) != len(args):
                raise ValueError(f"verb {verb!r} is used with {forms[verb]} and {len(args)} args")
            slots = constants.setdefault(verb, [set() for _ in args])
            present = scene_entities(scene)
            for slot, arg in zip(slots, args, strict=True):
                if arg not in present:
                    slot.add(arg)
            before.setdefault(verb, []).append(_conditions(scene, args))
            uses.setdefault(verb, []).append((args, scene))
            if len(example) > 2:
                after.setdefault(verb, []).append(_conditions(example[2], args))
                if not (len(example) > 3 and example[3]):
                    moves.setdefault(verb, []).append(
                        (_effect_templates(scene, args), _effect_templates(example[2], args))
                    )
                    frames.setdefault(verb, []).append(
                        _other_relations(scene, args) == _other_relations(example[2], args)
                    )
                    placed.append((verb, args, scene, example[2]))
                    outcomes.setdefault(verb, []).append(set(_about(example[2], args).values()))
        requires: dict[str, list[str]] = {}
        forbids: dict[str, list[str]] = {}
        for verb, scenes in before.items():
            if len(scenes) < MIN_EXAMPLES:
                continue
            seen = set().union(*scenes)
            requires[verb] = sorted(  # about the arguments themselves, never "anyone"
                t
                for t in seen
                if WILDCARD not in t and sum(t in s for s in scenes) >= REQUIRED_SHARE * len(scenes)
            )
            results = after.get(verb, [])
            effects = set().union(*results) if results else set()
            forbids[verb] = sorted(
                t
                for t in effects - seen
                if sum(t in s for s in results) >= EFFECT_SHARE * len(results)
            )
        ordered = {
            verb: positions
            for verb, used in uses.items()
            if (positions := _ordered_positions(used, forms[verb], forbids.get(verb, [])))
        }
        fixed = {verb: names for verb, used in uses.items() if (names := _fixed(used))}
        never = {
            verb: roles
            for verb, used in uses.items()
            if (roles := _never(used, fixtures or set())) and any(roles)
        }
        adds, clears = _effects(moves)
        left_after = {
            verb: sorted(set().union(*left))
            for verb, left in outcomes.items()
            if len(left) >= MIN_EXAMPLES
        }
        return cls(
            forms,
            {v: [sorted(s) for s in slots] for v, slots in constants.items()},
            {v: t for v, t in requires.items() if t},
            {v: t for v, t in forbids.items() if t},
            shortest_plan,
            ordered,
            fixed,
            _done_forbidden(starts, goals),
            never,
            adds,
            clears,
            sorted(
                verb
                for verb, kept in frames.items()
                if len(kept) >= MIN_EXAMPLES and sum(kept) >= REQUIRED_SHARE * len(kept)
            ),
            {verb: names for verb, used in uses.items() if (names := _families(used))},
            _done_required(goals),
            PositionEffects.learn(placed),
            sorted(relation_forms),
            left_after,
        )

    def check(self, edge: str, scene: str, edges_before: int | None = None) -> str | None:
        """Why `edge` is not a consistent subgoal in `scene`, or None when it is.
        `edges_before`: how many edges the plan has taken since the episode's start (None:
        not known, `<done>`'s length is not checked)."""
        if edge == DONE_EDGE:
            if edges_before is not None and edges_before < self.shortest_plan:
                return (
                    f"plan: <done> after {edges_before} edges; no training episode reached "
                    f"its goal in fewer than {self.shortest_plan}"
                )
            holding = _line_templates(scene)
            for template in self.done_forbids:
                if template in holding:
                    return f"goal: <done> while {template!r}; no successful episode ended so"
            facts, present = _goal_facts(scene), scene_entities(scene)
            for template, names in self.done_requires:
                if template not in facts and set(names) <= present:
                    return f"goal: <done> before {template!r}; every successful episode ended so"
            return None
        parsed = parse_edge(edge)
        if parsed is None:
            return "syntax: not of the form verb(arg, ...)"
        verb, args = parsed
        if verb not in self.forms:
            return f"syntax: unknown subgoal {verb!r} (known: {', '.join(sorted(self.forms))})"
        if len(args) != self.forms[verb]:
            return f"syntax: {verb} takes {self.forms[verb]} arguments, got {len(args)}"
        for position, name in self.fixed.get(verb, {}).items():
            if args[position] != name:
                return f"template: {verb} takes {name!r} at argument {position}, as in training"
        for position, names in enumerate(self.never.get(verb, [])):
            if args[position] in names:
                return f"template: {verb} never took {args[position]!r} at argument {position}"
        for position, family in self.family.get(verb, {}).items():
            match = _NUMBERED.match(args[position])
            if match is None or match.group(1) != family:
                return f"template: {verb} takes a {family} N at argument {position}, as in training"
        present = scene_entities(scene)
        for position, arg in enumerate(args):
            if arg not in present and arg not in self.constants[verb][position]:
                return f"scene: {arg!r} is not in the scene graph"
        facts = _facts(scene)
        for template in self.requires.get(verb, []):
            if _fill(template, args) not in facts:
                return f"scene: {verb} needs {_fill(template, args)!r}"
        holding = _conditions(scene, args)
        for template in self.forbids.get(verb, []):
            if template in holding:
                what = _fill(template, args).replace(WILDCARD, "something")
                return f"scene: {verb} is pointless while {what!r}"
        for position in self.ordered.get(verb, []):
            lowest = _lowest_allowed(self.forbids.get(verb, []), scene, args, position)
            if lowest is not None and args[position] != lowest:
                return f"order: {verb} takes {lowest!r} before {args[position]!r}"
        return None

    def _argument_candidates(self, scene: str) -> list[tuple[str, list[list[str]]]]:
        """Per known form (by verb), each argument position's candidates in `scene`: its
        fixed name where it has one, else the scene's nodes and the position's training
        constants, sorted."""
        present = sorted(scene_entities(scene))
        out = []
        for verb, arity in sorted(self.forms.items()):
            fixed = self.fixed.get(verb, {})
            constants = self.constants.get(verb, [[]] * arity)
            slots = [
                [fixed[i]] if i in fixed else sorted({*present, *constants[i]})
                for i in range(arity)
            ]
            out.append((verb, slots))
        return out

    def longest_edge(self, scene: str, length: Callable[[str], int]) -> str | None:
        """The longest edge by `length` (a tokenizer's count) that `check` could let through
        in `scene`, found without checking any: each known form with each argument the
        `length`-longest of that position's candidates (those of `consistent_edges`). That
        is the longest where `length` adds up over the arguments, as a word-level or
        GPT-2-style tokenizer's does (it cuts at `(`, `,` and spaces). None for a grammar
        without forms. The beam search ends there (decoding.py): a longer edge could only
        fail the filter."""
        best: tuple[int, str] | None = None
        for verb, slots in self._argument_candidates(scene):
            if not all(slots):
                continue  # a position no name can fill: no edge of this form passes
            args = [names[0] for names in slots]
            for i, names in enumerate(slots):
                sizes = [length(_written(verb, [*args[:i], n, *args[i + 1 :]])) for n in names]
                args[i] = names[sizes.index(max(sizes))]
            edge = _written(verb, args)
            if best is None or length(edge) > best[0]:
                best = (length(edge), edge)
        return best[1] if best is not None else None

    def consistent_edges(self, scene: str, edges_before: int | None = None) -> list[str]:
        """Every edge `check` lets through in `scene`: each known form with each argument
        one of the scene's nodes or that position's training constants (its fixed name
        where it has one), and `<done>`; in a stable order. The search draws on these when
        the LM's own proposals from a node fail the filter (tree_search.py)."""
        out = []
        for verb, slots in self._argument_candidates(scene):
            for args in itertools.product(*slots):
                if len(set(args)) < len(args):
                    continue  # no training subgoal names one node twice
                edge = _written(verb, args)
                if self.check(edge, scene, edges_before) is None:
                    out.append(edge)
        if self.check(DONE_EDGE, scene, edges_before) is None:
            out.append(DONE_EDGE)
        return out

    def effect_errors(self, edge: str, parent: str, child: str) -> list[str]:
        """Where `child`, predicted for `edge` from `parent`, misses the edge's learned
        effects: each added template it lacks and each cleared one it still holds, filled
        with the arguments (`missing 'small charger inside strip socket 0'` after an
        insert), and, for a verb that `keeps` them, the other objects' relations it lost or
        gained. Empty for `<done>`, an edge of no known form, or a verb with none learned."""
        parsed = parse_edge(edge)
        if parsed is None or parsed[0] not in self.forms:
            return []
        verb, args = parsed
        holding = _effect_templates(child, args)
        out = [f"missing {_fill(t, args)!r}" for t in self.adds.get(verb, []) if t not in holding]
        out += [f"still {_fill(t, args)!r}" for t in self.clears.get(verb, []) if t in holding]
        unreadable = _unreadable(child, self.relation_forms)
        if verb in self.keeps:
            before, after = _other_relations(parent, args), _other_relations(child, args)
            out += [f"lost {line!r}" for line in sorted(before - after)]
            out += [f"gained {line!r}" for line in sorted(after - before) if line not in unreadable]
        out += [f"unreadable {line!r}" for line in unreadable]
        named = {_fill(t, args) for t in self.clears.get(verb, [])} | set(unreadable)
        out += [f"unlike {ln!r}" for ln in self._unlike(verb, args, child) if ln not in named]
        return out + self.positions.errors(verb, args, parent, child)

    def _unlike(self, verb: str, args: tuple[str, ...], child: str) -> list[str]:
        """`child`'s relation lines about the arguments that followed no use of `verb` that
        did not fail (a charger `on table` after an insert): what a failure leaves."""
        if verb not in self.results:
            return []
        known = set(self.results[verb])
        return sorted(line for line, t in _about(child, args).items() if t not in known)

    def with_effects(self, edge: str, parent: str, child: str) -> str:
        """`child` rewritten to hold `edge`'s learned effects: a cleared relation line
        removed, a missing one added, a missing state written on its node's line, and for
        a verb that `keeps` them the other objects' relations put back as in `parent`, and
        a relation line of no training form, or one about the arguments that followed no
        use of the verb that did not fail, dropped (the executor would wait for it). The
        node lines' positions are the world model's, except the first argument's where it
        is written beyond its learned place's tolerance (`positions`): it is moved there."""
        parsed = parse_edge(edge)
        if parsed is None or parsed[0] not in self.forms:
            return child
        verb, args = parsed
        drop = {_fill(t, args) for t in self.clears.get(verb, [])}
        drop |= set(_unreadable(child, self.relation_forms)) | set(self._unlike(verb, args, child))
        if verb in self.keeps:
            drop |= _other_relations(child, args) - _other_relations(parent, args)
        lines = [ln for ln in child.splitlines() if ln.strip() not in drop]
        if verb in self.keeps:
            lost = _other_relations(parent, args) - _other_relations(child, args)
            lines += sorted(lost)
        holding = _effect_templates("\n".join(lines), args)
        for template in self.adds.get(verb, []):
            if template in holding:
                continue
            filled = _fill(template, args)
            if _is_state(template):
                node, state = filled.rsplit(" ", 1)
                lines = _set_state("\n".join(lines), node, state).splitlines()
            else:
                lines.append(filled)
        return self.positions.apply(verb, args, parent, "\n".join(lines))

    def to_json(self) -> dict[str, Any]:
        return {
            "forms": dict(sorted(self.forms.items())),
            "constants": self.constants,
            "requires": self.requires,
            "forbids": self.forbids,
            "shortest_plan": self.shortest_plan,
            "ordered": self.ordered,
            "fixed": {v: {str(k): n for k, n in p.items()} for v, p in self.fixed.items()},
            "done_forbids": self.done_forbids,
            "never": self.never,
            "adds": self.adds,
            "clears": self.clears,
            "keeps": self.keeps,
            "family": {v: {str(k): n for k, n in p.items()} for v, p in self.family.items()},
            "done_requires": [[t, names] for t, names in self.done_requires],
            "positions": self.positions.to_json(),
            "relation_forms": self.relation_forms,
            "results": self.results,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> SubgoalGrammar:
        return cls(
            {str(k): int(v) for k, v in data["forms"].items()},
            {str(k): [list(map(str, s)) for s in v] for k, v in data["constants"].items()},
            {str(k): list(map(str, v)) for k, v in data.get("requires", {}).items()},
            {str(k): list(map(str, v)) for k, v in data.get("forbids", {}).items()},
            int(data.get("shortest_plan", 0)),  # grammars from before it: no length check
            {str(k): list(map(int, v)) for k, v in data.get("ordered", {}).items()},
            {  # grammars from before it: no argument is fixed
                str(v): {int(k): str(n) for k, n in p.items()}
                for v, p in data.get("fixed", {}).items()
            },
            list(map(str, data.get("done_forbids", []))),  # before it: no goal check
            {  # grammars from before it: every node in every role
                str(v): [list(map(str, names)) for names in roles]
                for v, roles in data.get("never", {}).items()
            },
            {str(k): list(map(str, v)) for k, v in data.get("adds", {}).items()},  # before
            {str(k): list(map(str, v)) for k, v in data.get("clears", {}).items()},  # them: none
            list(map(str, data.get("keeps", []))),
            {
                str(v): {int(k): str(n) for k, n in p.items()}
                for v, p in data.get("family", {}).items()
            },
            [(str(t), list(map(str, names))) for t, names in data.get("done_requires", [])],
            PositionEffects.from_json(data.get("positions", {})),  # before them: none
            list(map(str, data.get("relation_forms", []))),  # before them: every line is read
            {str(k): list(map(str, v)) for k, v in data.get("results", {}).items()},
        )
