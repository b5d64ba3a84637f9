"""The scripted demonstrations by task name: one entry per task that has scripts, so the
dataset generator, the video renderer and the takeovers of System 1's rollouts run a path
the same way."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from sim.core.scripted.drawer_packing import packing_script
from sim.core.scripted.plug_insertion import insertion_script
from sim.core.scripted.steps import Script, run_steps
from sim.core.scripted.teleop import KeyframeHook, OperatorStyle, Teleoperator, TickHook
from sim.core.tasks.base import ManipulationTask, State
from sim.core.tasks.drawer_packing.task import DrawerPackingTask
from sim.core.tasks.plug_insertion.task import PlugInsertionTask

ScriptBuilder = Callable[[ManipulationTask, State, tuple[str, ...]], Script]


def _insertion(task: ManipulationTask, state: State, path: tuple[str, ...]) -> Script:
    assert isinstance(task, PlugInsertionTask)
    return insertion_script(task, state, path)


def _packing(task: ManipulationTask, state: State, path: tuple[str, ...]) -> Script:
    assert isinstance(task, DrawerPackingTask)
    return packing_script(task, state, path[0])


SCRIPTS: dict[str, ScriptBuilder] = {
    PlugInsertionTask.name: _insertion,
    DrawerPackingTask.name: _packing,
}


def script_for(task: ManipulationTask, state: State, path: tuple[str, ...]) -> Script:
    """The script of a path (an insertion order, or `(strategy,)`) in this scene."""
    if task.name not in SCRIPTS:
        known = ", ".join(sorted(SCRIPTS))
        raise KeyError(f"no demonstration scripts for task {task.name!r}; known: {known}")
    return SCRIPTS[task.name](task, state, path)


def run_script(
    task: ManipulationTask,
    state: State,
    path: tuple[str, ...],
    rng: np.random.Generator,
    style: OperatorStyle,
    on_tick: TickHook | None = None,
    on_keyframe: KeyframeHook | None = None,
) -> Teleoperator:
    """Run the whole path from the reset state, as a demonstration."""
    script = script_for(task, state, path)
    op = Teleoperator(task, state, rng, style, on_tick, yaw=script.yaw, on_keyframe=on_keyframe)
    run_steps(op, script)
    return op
