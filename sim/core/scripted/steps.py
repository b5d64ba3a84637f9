"""A demonstration script as a list of subgoal edges, each the operator's way of doing it,
so a run can start at any edge: from the reset state (a demonstration) or from wherever a
policy left the robot (a takeover, pipelines/takeovers/takeover.py). Each step reads
the scene when it starts (object poses, the hold offset), not when the script was built."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from sim.core.scripted.teleop import Teleoperator


@dataclass(frozen=True)
class ScriptStep:
    label: str  # the subgoal edge, e.g. `grasp(small charger)`
    act: Callable[[Teleoperator], bool]  # False once the episode has ended


@dataclass(frozen=True)
class Script:
    steps: tuple[ScriptStep, ...]
    yaw: float = 0.0  # the hand's yaw about the vertical for the whole script
    settle_ticks: int = 15  # held after the last edge, so the physics can judge the outcome

    @property
    def labels(self) -> list[str]:
        return [s.label for s in self.steps]


def run_steps(op: Teleoperator, script: Script, first: int = 0, begun: bool = False) -> bool:
    """Run the script's steps from `first` on; True when every one finished and the scene
    settled, False once the episode ended on the way (a success ends it too). `begun`:
    step `first` is already under way (its edge was started by someone else, so it is
    not begun again: a takeover continues the policy's edge)."""
    for k in range(first, len(script.steps)):
        step = script.steps[k]
        if not (begun and k == first):
            op.begin(step.label)
        if not step.act(op):
            return False
    return op.wait(script.settle_ticks)
