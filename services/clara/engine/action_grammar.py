"""Parse `robot.<action>(<argument>)` lines against a robot's action grammar, and ground
them against the scene (our addition to CLARA, measured by ablation: the seed's failure
analysis, App. A.3, shows consistent but ungrounded plans slipping through as clear)."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

_LINE = re.compile(r"robot\.([A-Za-z_][A-Za-z0-9_]*)\(\s*([^()]*?)\s*\)")


@dataclass(frozen=True)
class Action:
    action: str
    argument: str

    def text(self) -> str:
        return f"robot.{self.action}({self.argument})"


@dataclass(frozen=True)
class ParsedPlan:
    actions: tuple[Action, ...]
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def parse_plan(text: str, max_steps: int = 8) -> ParsedPlan:
    """Actions in order until `robot.done()`. A generation with no action at all, or with an
    action that is not of the `robot.x(y)` form, is a parse failure (counted, never hidden).
    The prompt already ends with `robot action: robot.`, so the first line may lack it."""
    lines = [line.strip() for line in text.strip().splitlines() if line.strip()]
    if lines and not lines[0].startswith("robot."):
        lines[0] = "robot." + lines[0].removeprefix("robot action:").strip()
    actions: list[Action] = []
    for line in lines:
        line = line.removeprefix("robot action:").strip()
        if not line.startswith("robot."):
            break  # the model moved on to something else: the plan ended
        match = _LINE.match(line)
        if match is None:
            return ParsedPlan(tuple(actions), f"not an action: {line[:60]!r}")
        name, argument = match.group(1).lower(), match.group(2).strip().strip("'\"")
        if name == "done":
            return ParsedPlan(tuple(actions))
        actions.append(Action(name, argument.lower()))
        if len(actions) >= max_steps:
            break
    if not actions:
        return ParsedPlan((), "no action in the generation")
    return ParsedPlan(tuple(actions))


def names_match(argument: str, name: str) -> bool:
    """An argument names a scene entity when one contains the other ("cup" ~ "blue cup")."""
    argument, name = argument.lower(), name.lower()
    return argument == name or argument in name or name in argument


def grounded(
    plan: ParsedPlan,
    action_set: Sequence[str],
    entities: Mapping[str, Sequence[str]],
    argument_types: Mapping[str, str] | None = None,
) -> bool:
    """Every action is in the robot's set and every argument names something in the scene:
    of the kind its action takes (`entities` by kind: object, person, place), or of any kind
    for an action without an argument type."""
    if not plan.ok or not plan.actions:
        return False
    types = argument_types or {}
    everything = [name for names in entities.values() for name in names]
    for a in plan.actions:
        if a.action not in action_set:
            return False
        kind = types.get(a.action)
        candidates = everything if kind is None else entities.get(kind, ())
        if a.argument and not any(names_match(a.argument, k) for k in candidates):
            return False
    return True
