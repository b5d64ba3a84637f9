"""Task registry: `load_task(name)`; an unknown name fails with the list of known ones."""

from __future__ import annotations

from collections.abc import Callable

from sim.core.tasks.base import ManipulationTask, Outcome, State, TaskConfig
from sim.core.tasks.drawer_packing.task import DrawerPackingTask
from sim.core.tasks.plug_insertion.task import PlugInsertionTask
from sim.core.tasks.tabletop.task import TabletopTask

TASKS: dict[str, Callable[[], ManipulationTask]] = {
    DrawerPackingTask.name: DrawerPackingTask,
    PlugInsertionTask.name: PlugInsertionTask,
    TabletopTask.name: TabletopTask,
}
_instances: dict[str, ManipulationTask] = {}


def load_task(name: str) -> ManipulationTask:
    if name not in TASKS:
        raise KeyError(f"unknown task {name!r}; known tasks: {', '.join(sorted(TASKS))}")
    if name not in _instances:
        _instances[name] = TASKS[name]()
    return _instances[name]


__all__ = ["TASKS", "ManipulationTask", "Outcome", "State", "TaskConfig", "load_task"]
