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
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from services.planner.engine.grammar.learning import (
    _lowest_allowed,
    learned_rules,
)
from services.planner.engine.grammar.position_effects import PositionEffects
from services.planner.engine.grammar.templates import (
    _NUMBERED,
    WILDCARD,
    _about,
    _conditions,
    _effect_templates,
    _facts,
    _fill,
    _goal_facts,
    _is_state,
    _line_templates,
    _other_relations,
    _set_state,
    _unreadable,
)
from shared.scene_text import (
    DONE_EDGE,
    parse_edge,
    scene_entities,
)
from shared.scene_text import written_edge as _written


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
        return cls(*learned_rules(examples, shortest_plan, starts, goals))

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
