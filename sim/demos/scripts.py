"""The scripted demonstrations by task name: one entry per task that has scripts, so the
dataset generator and the video renderer run a path the same way."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from sim.demos.drawer_packing import run_packing
from sim.demos.plug_insertion import run_insertion
from sim.demos.teleop import KeyframeHook, OperatorStyle, Teleoperator, TickHook
from sim.tasks.base import ManipulationTask, State
from sim.tasks.drawer_packing.task import DrawerPackingTask
from sim.tasks.plug_insertion.task import PlugInsertionTask

Script = Callable[..., Teleoperator]


def _insertion(
    task: ManipulationTask, state: State, path: tuple[str, ...], *args: object
) -> Teleoperator:
    assert isinstance(task, PlugInsertionTask)
    return run_insertion(task, state, path, *args)  # type: ignore[arg-type]


def _packing(
    task: ManipulationTask, state: State, path: tuple[str, ...], *args: object
) -> Teleoperator:
    assert isinstance(task, DrawerPackingTask)
    return run_packing(task, state, path[0], *args)  # type: ignore[arg-type]


SCRIPTS: dict[str, Script] = {PlugInsertionTask.name: _insertion, DrawerPackingTask.name: _packing}


def run_script(
    task: ManipulationTask,
    state: State,
    path: tuple[str, ...],
    rng: np.random.Generator,
    style: OperatorStyle,
    on_tick: TickHook | None = None,
    on_keyframe: KeyframeHook | None = None,
) -> Teleoperator:
    """Run the path (an insertion order, or `(strategy,)`) of the task's script."""
    if task.name not in SCRIPTS:
        known = ", ".join(sorted(SCRIPTS))
        raise KeyError(f"no demonstration scripts for task {task.name!r}; known: {known}")
    return SCRIPTS[task.name](task, state, path, rng, style, on_tick, on_keyframe)
