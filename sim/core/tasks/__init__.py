"""Task registry: `load_task(name)`; an unknown name fails with the list of known ones.

Every task is a `Task`; all but the persona stage are `ManipulationTask`s, which is what the
pipelines replaying demonstrations load by a name they read, so `load_task` is typed so:
the persona stage by its name, any other name as a manipulation task. Code that holds any
task (the simulator service) keeps it as a `Task`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal, overload

from sim.core.tasks.base import ManipulationTask
from sim.core.tasks.drawer_packing.task import DrawerPackingTask
from sim.core.tasks.persona_stage.task import PersonaStageTask
from sim.core.tasks.plug_insertion.task import PlugInsertionTask
from sim.core.tasks.tabletop.task import TabletopTask
from sim.core.tasks.task import Outcome, State, Task, TaskConfig

TASKS: dict[str, Callable[[], Task]] = {
    DrawerPackingTask.name: DrawerPackingTask,
    PersonaStageTask.name: PersonaStageTask,
    PlugInsertionTask.name: PlugInsertionTask,
    TabletopTask.name: TabletopTask,
}
_instances: dict[str, Task] = {}


@overload
def load_task(name: Literal["persona_stage"]) -> PersonaStageTask: ...  # type: ignore[overload-overlap]
@overload
def load_task(name: str) -> ManipulationTask: ...
def load_task(name: str) -> Task:
    if name not in TASKS:
        raise KeyError(f"unknown task {name!r}; known tasks: {', '.join(sorted(TASKS))}")
    if name not in _instances:
        _instances[name] = TASKS[name]()
    return _instances[name]


__all__ = ["TASKS", "ManipulationTask", "Outcome", "State", "Task", "TaskConfig", "load_task"]
