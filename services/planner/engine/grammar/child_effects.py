"""What the search does with a predicted child that misses its edge's learned effects
(Algorithm 1, line 6; `SearchParams.effects`).

The world model (the LM's child prediction) writes the node an edge leads to. Off its
training scenes it can write one the edge cannot have led to: the child of
`insert(small charger, strip socket 0)` without `small charger inside strip socket 0`, a
grasp's child with the gripper still open, or one without another charger's `inside dock`.
The consistency filter then checks the next edges against that wrong node, and the search
plans the same insert again and reports the plan complete (`make demo`'s unseen-strip
scene, seed 1,000,003, did). The effects are learned from the training
transitions (`SubgoalGrammar.adds`, `clears` and `keeps`), so no task-specific code says
what an insert does.

Policies, by name:
- `repair` (the default): the child is rewritten to hold the effects
  (`SubgoalGrammar.with_effects`); the lines changed are kept on the node
  (`TreeNode.corrected`). The object positions stay the world model's, except where the
  grammar's learned position effects say otherwise (position_effects.py: the edge's
  object written beyond its learned place, another object moved by a verb that leaves
  them be), and lines of no training form, or that only a failure left, are dropped.
- `fail`: the child is kept as predicted and read as a failure, the first-exit set F of
  App. B: V = 0, not expanded. Full's world model learned from failed demonstrations too,
  whose failed inserts left the charger out (137 of the plug training split's inserts),
  so a child without the effect may be what it predicts will go wrong. On 15 unseen
  development plug scenes the committed Full planner completed 4 plans with `fail` and 9
  with `repair` (seen: 12 and 12), and `repair` plans the demo's scene right, so `repair`
  is every variant's default (docs/planner.md).
- `prune`: the child is dropped and its edge listed among the rejected ones with the
  effects it missed; a parent left with no child is a dead end.
- `off`: the child is kept as predicted (the search before this module).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from services.planner.engine.grammar.subgoal_grammar import SubgoalGrammar
from services.planner.engine.text.scene_delta import canonical


@dataclass(frozen=True)
class ChildVerdict:
    scene: str | None  # the child to keep; None: drop it
    errors: tuple[str, ...] = ()  # the effects the prediction missed
    corrected: tuple[str, ...] = ()  # lines the policy changed (repair)
    failed: bool = False  # read as entering failure: V = 0, not expanded


# (grammar, edge, parent node, predicted child) -> what to keep
EffectPolicy = Callable[[SubgoalGrammar, str, str, str], ChildVerdict]


def _off(grammar: SubgoalGrammar, edge: str, parent: str, child: str) -> ChildVerdict:
    return ChildVerdict(child)


def _prune(grammar: SubgoalGrammar, edge: str, parent: str, child: str) -> ChildVerdict:
    errors = tuple(grammar.effect_errors(edge, parent, child))
    return ChildVerdict(None if errors else child, errors)


def _fail(grammar: SubgoalGrammar, edge: str, parent: str, child: str) -> ChildVerdict:
    errors = tuple(grammar.effect_errors(edge, parent, child))
    return ChildVerdict(child, errors, failed=bool(errors))


def _repair(grammar: SubgoalGrammar, edge: str, parent: str, child: str) -> ChildVerdict:
    errors = tuple(grammar.effect_errors(edge, parent, child))
    if not errors:
        return ChildVerdict(child)
    fixed = canonical(grammar.with_effects(edge, parent, child))
    before, after = set(child.splitlines()), set(fixed.splitlines())
    changed = tuple(
        [f"- {ln}" for ln in sorted(before - after)] + [f"+ {ln}" for ln in sorted(after - before)]
    )
    return ChildVerdict(fixed, errors, changed)


EFFECT_POLICIES: dict[str, EffectPolicy] = {
    "fail": _fail,
    "repair": _repair,
    "prune": _prune,
    "off": _off,
}


def get_effect_policy(name: str) -> EffectPolicy:
    try:
        return EFFECT_POLICIES[name]
    except KeyError:
        known = ", ".join(sorted(EFFECT_POLICIES))
        raise ValueError(f"unknown effects policy {name!r} (known: {known})") from None
