"""`GET /tasks`, `GET /tasks/{name}`: the task registry and every config."""

from __future__ import annotations

import sys
from typing import Annotated

from fastapi import APIRouter, Path

from shared.conventions import CONTROL_HZ
from shared.models.sim import ConfigPublic, TaskPublic, TasksPublic
from shared.problem import ProblemError
from sim.core.tasks import TASKS, load_task
from sim.core.tasks.task import Task

router = APIRouter(prefix="/tasks", tags=["tasks"])


def task_public(task: Task) -> TaskPublic:
    configs = [
        ConfigPublic(name=c.name, split=c.split, instruction=c.instruction)
        for c in task.configs().values()
    ]
    # The task module's docstring is the task's description (configs, G and F).
    module_doc = sys.modules[type(task).__module__].__doc__ or ""
    return TaskPublic(
        name=task.name,
        description=" ".join(module_doc.split()),
        robot=task.robot.name,
        action_dim=task.robot.action_dim,
        action_names=task.robot.action_names,
        control_hz=CONTROL_HZ,
        max_ticks=task.max_ticks,
        splits=sorted({c.split for c in configs}),
        configs=configs,
    )


@router.get("", response_model=TasksPublic, summary="List tasks and their configs")
async def list_tasks() -> TasksPublic:
    data = [task_public(load_task(name)) for name in sorted(TASKS)]
    return TasksPublic(data=data, count=len(data))


@router.get("/{name}", response_model=TaskPublic, summary="One task")
async def get_task(
    name: Annotated[str, Path(max_length=64, description="Task name.")],
) -> TaskPublic:
    if name not in TASKS:
        raise ProblemError(404, f"unknown task {name!r}; known tasks: {', '.join(sorted(TASKS))}")
    return task_public(load_task(name))
