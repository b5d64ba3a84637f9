"""The learners of the subgoal grammar's rules from training uses (subgoal_grammar.py's
docstring says what each rule is and why): lowest-first order, fixed arguments, argument
roles, families, the effects a verb adds and clears, and what `<done>` requires and forbids.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from services.planner.engine.grammar.position_effects import PositionEffects
from services.planner.engine.grammar.templates import (
    _NUMBERED,
    EFFECT_SHARE,
    MIN_EXAMPLES,
    REQUIRED_SHARE,
    WILDCARD,
    _about,
    _conditions,
    _effect_templates,
    _form,
    _goal_facts,
    _is_state,
    _line_templates,
    _names_in,
    _other_relations,
    _templates,
)
from shared.scene_text import (
    DONE_EDGE,
    parse_edge,
    relation_lines,
    scene_entities,
)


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


def learned_rules(
    examples: Iterable[tuple[str, str] | tuple[str, str, str] | tuple[str, str, str, bool]],
    shortest_plan: int,
    starts: Sequence[str],
    goals: Sequence[str],
) -> tuple[Any, ...]:
    """`SubgoalGrammar`'s fields, in order, learned from (edge, scene it left[, scene it led
    to[, whether it entered failure]]) of the training set (`SubgoalGrammar.from_examples`)."""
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
            t for t in effects - seen if sum(t in s for s in results) >= EFFECT_SHARE * len(results)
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
    return (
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
