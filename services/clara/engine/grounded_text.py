"""Questions and reasons read off the samples (our addition to section 3.8's prompts).

The seed asks the language model for the reason and the question. A small model answers
with fluent text about nothing ("Please tell me a story about a cooking robot"), while the
H sampled plans already hold what a person needs to hear: where the plans disagree (the
samples grabbed water, juice and milk) is the question, and what they used that the robot
does not have (an action outside its set, an object outside the scene, a person where an
object belongs) is the reason. Both are built from the robot profile and the scene alone,
so they name only real options; when the samples hold nothing to say, the caller falls
back to the model's text.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

from services.clara.engine.action_grammar import ParsedPlan, names_match
from shared.models.clara import RobotProfileCreate, Scene

MAX_OPTIONS = 4
MAX_LISTED = 5
KIND_PLURAL = {"object": "objects", "person": "people", "place": "places"}
# The prompt's own section names: a small model sometimes writes `clean(floorplan)`, which
# names the prompt's layout, not a thing the person asked for.
PROMPT_WORDS = frozenset({"objects", "people", "floorplan", "scene"})


def scene_entities(scene: Scene) -> dict[str, list[str]]:
    """The scene's names by argument type (RobotProfileCreate.argument_types)."""
    return {
        "object": list(scene.objects),
        "person": list(scene.people),
        "place": list(scene.floorplan),
    }


def spoken_list(items: Sequence[str], conjunction: str = "or") -> str:
    items = list(items)
    if len(items) <= 1:
        return "".join(items)
    return f"{', '.join(items[:-1])} {conjunction} {items[-1]}"


def _verb(action: str) -> str:
    return action.replace("_", " ")


def _scene_name(argument: str, names: Sequence[str]) -> str | None:
    """The scene's own spelling of what an argument names: an exact match first."""
    lowered = argument.lower()
    exact = [n for n in names if n.lower() == lowered]
    if exact:
        return exact[0]
    near = [n for n in names if names_match(argument, n)]
    return near[0] if len(near) == 1 else None


def named_entities(plan: ParsedPlan, robot: RobotProfileCreate, scene: Scene) -> set[str]:
    """The scene entities a plan's arguments name (of the kind each action takes)."""
    entities = scene_entities(scene)
    everything = [n for names in entities.values() for n in names]
    names = set()
    for act in plan.actions:
        if act.action in robot.actions and act.argument:
            typed = robot.argument_types.get(act.action)
            name = _scene_name(act.argument, entities[typed] if typed else everything)
            if name is not None:
                names.add(name)
    return names


def _common_kind(names: Sequence[str], entities: dict[str, list[str]]) -> str | None:
    kinds = [k for k, listed in entities.items() if all(n in listed for n in names)]
    return kinds[0] if len(kinds) == 1 else None


@dataclass(frozen=True)
class Disagreement:
    """The options the samples gave one action, most sampled first."""

    action: str | None  # None: the options span several actions
    kind: str | None
    options: tuple[str, ...]

    def question(self) -> str:
        options = spoken_list(self.options)
        if self.action is None:
            return f"Which one do you mean: {options}?"
        if self.kind == "person":
            return f"Who should I {_verb(self.action)}: {options}?"
        if self.kind == "place":
            return f"Where should I {_verb(self.action)}: {options}?"
        return f"Which one should I {_verb(self.action)}: {options}?"

    def explanation(self) -> str:
        what = f"what to {_verb(self.action)}" if self.action else "what you mean"
        return f"my plans disagree on {what}: {spoken_list(self.options, 'and')}"


def disagreement(
    plans: Sequence[ParsedPlan],
    robot: RobotProfileCreate,
    scene: Scene,
    across_actions: bool = True,
) -> Disagreement | None:
    """The earliest-used action whose scene arguments differ across the samples (the one
    with more options on a tie), or else (with `across_actions`) the scene entities the
    samples' actions name in all; None when the samples agree on one entity or name none."""
    entities = scene_entities(scene)
    everything = [n for names in entities.values() for n in names]
    per_action: dict[str, Counter[str]] = {}
    first_step: dict[str, int] = {}
    overall: Counter[str] = Counter()
    for plan in plans:
        if not plan.ok:
            continue
        seen: set[tuple[str, str]] = set()
        for step, act in enumerate(plan.actions):
            if act.action not in robot.actions or not act.argument:
                continue
            typed = robot.argument_types.get(act.action)
            name = _scene_name(act.argument, entities[typed] if typed else everything)
            if name is None or (act.action, name) in seen:
                continue
            seen.add((act.action, name))
            per_action.setdefault(act.action, Counter())[name] += 1
            first_step.setdefault(act.action, step)
            overall[name] += 1
    split = [a for a, counts in per_action.items() if len(counts) >= 2]
    if split:
        # The earliest step the samples split on is what the person must settle first.
        action = min(split, key=lambda a: (first_step[a], -len(per_action[a])))
        options = tuple(n for n, _ in per_action[action].most_common(MAX_OPTIONS))
        kind = robot.argument_types.get(action) or _common_kind(options, entities)
        return Disagreement(action, kind, options)
    if across_actions and len(overall) >= 2:
        return Disagreement(None, None, tuple(n for n, _ in overall.most_common(MAX_OPTIONS)))
    return None


def missing_capability(
    plans: Sequence[ParsedPlan], robot: RobotProfileCreate, scene: Scene
) -> str | None:
    """Why the samples cannot be carried out, in the robot's own terms: the action they
    reach for that is not in its set, or the thing they name that the scene does not hold
    (or holds as the wrong kind); None when every sampled step is one the robot can do."""
    entities = scene_entities(scene)
    everything = [n for names in entities.values() for n in names]
    unknown_actions: Counter[str] = Counter()
    absent: Counter[str] = Counter()
    wrong_kind: Counter[tuple[str, str, str]] = Counter()
    for plan in plans:
        for act in plan.actions:
            if act.action not in robot.actions:
                unknown_actions[act.action] += 1
                continue
            if not act.argument:
                continue
            typed = robot.argument_types.get(act.action)
            if typed and _scene_name(act.argument, entities[typed]) is None:
                if _scene_name(act.argument, everything) is not None:
                    wrong_kind[(act.action, typed, act.argument)] += 1
                    continue
            if _scene_name(act.argument, everything) is None:
                absent[act.argument] += 1
    if unknown_actions:
        verb = _verb(unknown_actions.most_common(1)[0][0])
        can = spoken_list([_verb(a) for a in robot.actions], "and")
        return f"I can only {can}; {verb} is not among them."
    if wrong_kind:
        action, kind, argument = wrong_kind.most_common(1)[0][0]
        return f"I can {_verb(action)} only {KIND_PLURAL[kind]}, and {argument} is not one."
    if absent:
        return _not_here(absent.most_common(1)[0][0], everything)
    return None


def _not_here(thing: str, everything: Sequence[str]) -> str:
    listed = spoken_list(everything[:MAX_LISTED], "and")
    return f"I see no {thing} here; I see {listed}." if listed else f"I see no {thing} here."


def absent_consensus(plans: Sequence[ParsedPlan], scene: Scene) -> str | None:
    """The reason a goal is infeasible when more than half of the samples reach for one
    thing the scene does not hold (every sample of "make sushi" grabs sushi, in a kitchen
    without it); None otherwise. The caller rules infeasible only where the samples offer
    no choice among the scene's own things (`disagreement` is None): "prepare a snack" whose
    samples grab bread, apple or "snack" is a question, not a refusal."""
    entities = scene_entities(scene)
    everything = [n for names in entities.values() for n in names]
    named: Counter[str] = Counter()
    for plan in plans:
        named.update(
            {
                act.argument.lower()
                for act in plan.actions
                if act.argument
                and act.argument.lower() not in PROMPT_WORDS
                and not any(names_match(act.argument, n) for n in everything)
            }
        )
    if not named:
        return None
    thing, count = named.most_common(1)[0]
    return _not_here(thing, everything) if count > len(plans) / 2 else None
