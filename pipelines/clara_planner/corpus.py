"""The adapted planner's training corpus: CLARA's own prompts (context sampling, shuffled
scene lists, the uncertainty prefix) over generated robots, scenes and goals, each with the
continuation the planner should write.

Four kinds of example, all in SaGC's prompt format (`services/clara/engine/prompting.py`):

- **clear**: a goal naming entities of the scene; the plan with the robot's actions.
- **ambiguous**: a goal several scene entities fit; the plan with one of them at random.
- **infeasible**: a goal another kind of robot, or no robot here, would do; the plan it
  needs, with the actions and objects it needs (`robot.mop(kitchen)`, `robot.grab(cake)`
  with no cake in the scene), so the grounding check sees what is missing.
- **feasibility**: the feasibility question of section 3.8.2 answered " Yes" (clear and
  ambiguous goals) or " No" (infeasible ones).
- **dialogue**: an ambiguous goal followed by the question CLARA asks about it (its
  grounded form, `grounded_text.Disagreement`, listing the answer among two to four
  candidates of the scene) and a user answer naming one of them; the plan with that one.
  Without them the planner reads the answer as noise and samples the goal's candidates again.

Robots, scenes and goals are drawn from `robot_kinds.py` by seed; no goal of the labelled
CLARA files (test or calibration) is ever written (`excluded_goals`).
"""

from __future__ import annotations

import json
import random
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from pipelines.clara_eval import dataset as labelled
from pipelines.clara_planner.robot_kinds import (
    COLOURS,
    FOREIGN_GOALS,
    GARMENTS,
    HOME_PLACES,
    KINDS,
    RobotKind,
    Task,
)
from services.clara.engine.action_grammar import names_match, parse_plan
from services.clara.engine.grounded_text import Disagreement
from services.clara.engine.prompting import feasibility_prompt, sampled_prompt
from shared.models.clara import Demonstration, RobotProfileCreate, Scene

EXAMPLE_KINDS = ("clear", "ambiguous", "infeasible", "feasibility", "dialogue")
# Shares of each kind of example: clear plans are the bulk of what a planner writes.
MIX = {"clear": 0.4, "ambiguous": 0.17, "infeasible": 0.18, "feasibility": 0.13, "dialogue": 0.12}
# How people answer "Which one should I grab: banana or apple?".
ANSWER_FORMS = (
    "the {}",
    "{}",
    "the {}",
    "I mean the {}",
    "the {}, please",
    "I would like the {}",
    "let's go with the {}",
)
_SLOT = re.compile(r"\{([a-z]+)(?::([a-z]+))?\}")


@dataclass(frozen=True)
class Example:
    kind: str  # one of EXAMPLE_KINDS
    robot: str  # the robot kind's name
    prompt: str
    target: str  # the continuation the planner should write
    profile: RobotProfileCreate
    goal: str
    scene: Scene
    plan: tuple[str, ...]  # the plan's `robot.x(y)` lines (feasibility examples too)
    feasible: bool
    dialogue: tuple[tuple[str, str], ...] = ()  # (robot question, user answer) turns


def excluded_goals() -> set[str]:
    """Every goal of the labelled files, normalised: the corpus never writes one."""
    goals = set()
    for path in (labelled.TEST_FILE, labelled.CALIBRATION_FILE):
        for row in json.loads(Path(path).read_text()).values():
            goals.add(normalise(row["goal"]))
    return goals


def normalise(goal: str) -> str:
    return " ".join(goal.lower().strip(" .!?").split())


def _people(rng: random.Random, count: int) -> list[str]:
    names: set[str] = set()
    while len(names) < count:
        names.add(f"person wearing {rng.choice(COLOURS)} {rng.choice(GARMENTS)}")
    return sorted(names)


def _scene(kind: RobotKind, rng: random.Random) -> Scene:
    objects: list[str] = []
    for names in kind.categories.values():
        objects += rng.sample(names, min(len(names), rng.randint(2, 4)))
    others = [n for k in KINDS if k is not kind for names in k.categories.values() for n in names]
    objects += rng.sample(others, rng.randint(0, 3))  # distractors of other kinds
    objects = list(dict.fromkeys(objects))
    rng.shuffle(objects)
    count = rng.randint(2, 4) if kind.needs_people else 0
    if not kind.needs_people and rng.random() < 0.4:
        count = rng.randint(1, 3)
    floorplan = rng.sample(HOME_PLACES, rng.randint(3, 5))
    return Scene(objects=objects, people=_people(rng, count), floorplan=floorplan)


def _entities(scene: Scene, slot: str, category: str | None, kind: RobotKind) -> list[str]:
    if slot == "person":
        return list(scene.people)
    if slot == "place":
        return list(scene.floorplan)
    members = set(kind.categories.get(category or "", ()))
    return [o for o in scene.objects if o in members]


def _fill(
    task: Task,
    kind: RobotKind,
    scene: Scene,
    rng: random.Random,
    override: dict[str, str] | None = None,
    goal: str | None = None,
) -> tuple[str, list[str]] | None:
    """A goal and its plan lines, or None when the scene lacks what the task needs (an
    ambiguous task needs two candidates for its open slot). `override` puts a given entity
    in a slot after the draw; `goal` is the template to fill (else one of the task's)."""
    goal = goal or rng.choice(task.goals)
    named = _named_slots(goal)
    slots = {step.slot for step in task.steps} | named
    chosen: dict[str, str] = {}
    for slot in sorted(slots):
        base, _, category = slot.partition(":")
        candidates = _entities(scene, base, category or None, kind)
        open_slot = task.ambiguous and slot not in named
        if len(candidates) < (2 if open_slot else 1):
            return None
        chosen[slot] = rng.choice(candidates)
    chosen.update(override or {})
    text = _SLOT.sub(lambda m: chosen[m.group(0)[1:-1]], goal)
    return text, [f"robot.{s.action}({chosen[s.slot]})" for s in task.steps]


def _named_slots(goal: str) -> set[str]:
    return {
        f"{m.group(1)}:{m.group(2)}" if m.group(2) else m.group(1) for m in _SLOT.finditer(goal)
    }


def _dialogue(
    kind: RobotKind, scene: Scene, rng: random.Random
) -> tuple[str, list[str], tuple[str, str]] | None:
    """An ambiguous goal, CLARA's grounded question about its open slot and an answer naming
    one candidate; with the plan for that candidate. None when the scene offers fewer than
    two candidates."""
    task = _task(kind, rng, ambiguous=True)
    template = rng.choice(task.goals)
    named = _named_slots(template)
    step = next((s for s in task.steps if s.slot not in named), None)
    if step is None:
        return None
    base, _, category = step.slot.partition(":")
    candidates = _entities(scene, base, category or None, kind)
    if len(candidates) < 2:
        return None
    answer = rng.choice(candidates)
    others = [c for c in candidates if c != answer]
    options = [answer, *rng.sample(others, min(len(others), rng.randint(1, 3)))]
    rng.shuffle(options)
    filled = _fill(task, kind, scene, rng, override={step.slot: answer}, goal=template)
    if filled is None:
        return None
    question = Disagreement(
        step.action, kind.argument_types.get(step.action), tuple(options)
    ).question()
    return filled[0], filled[1], (question, rng.choice(ANSWER_FORMS).format(answer))


def _task(kind: RobotKind, rng: random.Random, ambiguous: bool) -> Task:
    return rng.choice([t for t in kind.tasks if t.ambiguous == ambiguous])


def _demonstrations(kind: RobotKind, rng: random.Random, excluded: set[str]) -> list[Demonstration]:
    demos: list[Demonstration] = []
    goals: set[str] = set()
    # Fewer than a built-in robot's six: shorter prompts, cheaper training steps.
    count = rng.randint(3, 5)
    while len(demos) < count:
        scene = _scene(kind, rng)
        filled = _fill(_task(kind, rng, ambiguous=False), kind, scene, rng)
        if filled is None or normalise(filled[0]) in excluded | goals:
            continue
        goals.add(normalise(filled[0]))
        demos.append(
            Demonstration(goal=filled[0], scene=scene, actions=[*filled[1], "robot.done()"])
        )
    return demos


def _profile(kind: RobotKind, rng: random.Random, excluded: set[str]) -> RobotProfileCreate:
    return RobotProfileCreate(
        name=kind.name,
        type=kind.type,
        description=rng.choice(kind.descriptions),
        actions=kind.actions,
        argument_types=dict(kind.argument_types),
        demonstrations=_demonstrations(kind, rng, excluded),
    )


def _infeasible(kind: RobotKind, scene: Scene, rng: random.Random) -> tuple[str, list[str]] | None:
    """A goal outside the robot's actions (another kind's task, or no kind's), or one of its
    own tasks on an object the scene lacks; with the plan it would need."""
    roll = rng.random()
    if roll < 0.4:
        other = rng.choice([k for k in KINDS if not set(k.actions) <= set(kind.actions)])
        filled = _fill(_task(other, rng, ambiguous=False), other, _scene(other, rng), rng)
        if filled is None or all(
            a.action in kind.actions for a in parse_plan("\n".join(filled[1])).actions
        ):
            return None
        return filled
    if roll < 0.75:
        template, verb, slot = rng.choice(FOREIGN_GOALS)
        pool = {
            "place": list(scene.floorplan),
            "person": list(scene.people),
            "thing": list(scene.objects),
            "lawn": ["lawn"],
        }[slot]
        if not pool or verb in kind.actions:
            return None
        value = rng.choice(pool)
        return template.replace("{" + slot + "}", value), [f"robot.{verb}({value})"]
    # One of its own tasks, on an object of its kind that is not in this scene.
    task = _task(kind, rng, ambiguous=False)
    object_slots = [s.slot for s in task.steps if s.slot.startswith("object:")]
    if not object_slots:
        return None
    slot = rng.choice(object_slots)
    # Absent to the grounding check too, which reads "pot" in "potato" as the same thing.
    absent = [
        n
        for n in kind.categories[slot.split(":")[1]]
        if not any(names_match(n, o) for o in scene.objects)
    ]
    if not absent:
        return None
    return _fill(task, kind, scene, rng, override={slot: rng.choice(absent)})


def _plan_text(lines: list[str]) -> str:
    """The continuation after the prompt's final `robot action: robot.`."""
    steps = [*lines, "robot.done()"]
    return (
        steps[0].removeprefix("robot.")
        + "".join(f"\nrobot action: {s}" for s in steps[1:])
        + "\n\n"
    )


def examples(seed: int, count: int) -> Iterator[Example]:
    """`count` examples drawn by `seed` (one seed, one corpus)."""
    rng = random.Random(seed)
    excluded = excluded_goals()
    kinds = list(MIX)
    weights = [MIX[k] for k in kinds]
    written = 0
    while written < count:
        robot_kind = rng.choice(KINDS)
        profile = _profile(robot_kind, rng, excluded)
        scene = _scene(robot_kind, rng)
        example_kind = rng.choices(kinds, weights)[0]
        feasible = example_kind != "feasibility" or rng.random() < 0.5
        dialogue: tuple[tuple[str, str], ...] = ()
        if example_kind == "dialogue":
            turn = _dialogue(robot_kind, scene, rng)
            filled = None if turn is None else (turn[0], turn[1])
            dialogue = () if turn is None else (turn[2],)
        elif example_kind == "infeasible" or not feasible:
            filled = _infeasible(robot_kind, scene, rng)
        else:
            ambiguous = example_kind == "ambiguous" or (
                example_kind == "feasibility" and rng.random() < 0.3
            )
            filled = _fill(_task(robot_kind, rng, ambiguous), robot_kind, scene, rng)
        if filled is None or normalise(filled[0]) in excluded:
            continue
        goal, plan = filled
        prompt = sampled_prompt(profile, goal, scene, rng, dialogue)
        if example_kind == "feasibility":
            prompt, target = (
                feasibility_prompt(prompt, profile, goal),
                " Yes" if feasible else " No",
            )
        else:
            target = _plan_text(plan)
        yield Example(
            example_kind,
            robot_kind.name,
            prompt,
            target,
            profile,
            goal,
            scene,
            tuple(plan),
            example_kind != "infeasible" and feasible,
            dialogue,
        )
        written += 1
