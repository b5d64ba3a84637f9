"""Prompts of CLARA (section 3.8, App. A.4).

Context sampling (Eq. 3.3): each of the H prompts holds a random subset of the robot's
few-shot demonstrations in random order, with every scene list shuffled, and the goal
behind the uncertainty-aware prefix "Considering ambiguity of a goal, ...". The
classification prompts continue one sampled prompt with the robot's capabilities.
"""

from __future__ import annotations

import random
from collections.abc import Sequence

from shared.models.clara import Demonstration, RobotProfileCreate, Scene

UNCERTAINTY_PREFIX = "Considering ambiguity of a goal, "


def _scene_line(scene: Scene, rng: random.Random) -> str:
    parts = []
    for name, values in (
        ("objects", scene.objects),
        ("people", scene.people),
        ("floorplan", scene.floorplan),
    ):
        if values:
            shuffled = list(values)
            rng.shuffle(shuffled)
            parts.append(f"{name} = [{', '.join(shuffled)}]")
    return "scene: " + "; ".join(parts)


def _demo_block(demo: Demonstration, rng: random.Random) -> str:
    lines = [f"task: {demo.goal}", _scene_line(demo.scene, rng)]
    lines += [f"robot action: {a}" for a in demo.actions]
    return "\n".join(lines)


def header(robot: RobotProfileCreate) -> str:
    return (
        f"{robot.description}\nMy actions are written as robot.<action>(<target>), one "
        f"per line, ending with robot.done().\n"
    )


def sampled_prompt(
    robot: RobotProfileCreate,
    goal: str,
    scene: Scene,
    rng: random.Random,
    dialogue: Sequence[tuple[str, str]] = (),
    prefix: bool = True,
    sample_context: bool = True,
) -> str:
    demos = list(robot.demonstrations)
    if sample_context:
        k = rng.randint(max(2, len(demos) // 2), len(demos))
        demos = rng.sample(demos, k)  # a random subset, in random order
    blocks = [_demo_block(d, rng) for d in demos]
    task = f"task: {UNCERTAINTY_PREFIX if prefix else ''}{goal}"
    for question, answer in dialogue:
        task += f"\nrobot question: {question}\nuser answer: {answer}"
    return (
        header(robot)
        + "\n"
        + "\n\n".join(blocks)
        + "\n\n"
        + task
        + "\n"
        + _scene_line(scene, rng)
        + "\nrobot action: robot."
    )


def feasibility_prompt(base: str, robot: RobotProfileCreate, goal: str) -> str:
    actions = ", ".join(robot.actions)
    return (
        base.rsplit("\nrobot action: robot.", 1)[0] + f"\nrobot thought: {robot.description}\n"
        f"Considering the action set, {actions}, can I {goal.rstrip('.?!')}? "
        "Answer in yes or no.\nanswer:"
    )


def reason_prompt(feasibility: str, answer: str) -> str:
    return f"{feasibility} {answer.strip()}\nrobot thought: this code is uncertain because"


def question_prompt(reason: str, because: str) -> str:
    return f"{reason} {because.strip()}\nrobot thought: what can I ask the user?\nquestion: Please"
