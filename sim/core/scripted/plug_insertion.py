"""Scripted demonstrations of plug insertion: one episode per insertion order (all
permutations of the chargers, filled right to left), executed by the teleoperator; the
physics decides success or failure."""

from __future__ import annotations

import itertools
from functools import partial

import numpy as np

from sim.core.scripted.skills import lower_into, pick_up
from sim.core.scripted.steps import Script, ScriptStep, run_steps
from sim.core.scripted.teleop import KeyframeHook, OperatorStyle, Teleoperator, TickHook
from sim.core.tasks.base import State, TaskConfig
from sim.core.tasks.plug_insertion.sockets import FLOOR_Z
from sim.core.tasks.plug_insertion.task import PlugInsertionTask, strip_block

# Height above the charger's origin (prong foot) where the fingers close on its head.
GRASP_HEIGHT = {"small": 0.04, "round": 0.04, "rectangular": 0.045}
SETTLE_TICKS = 15


def insertion_orders(config: TaskConfig) -> list[tuple[str, ...]]:
    return list(itertools.permutations(config.params["chargers"]))


def insertion_script(task: PlugInsertionTask, state: State, order: tuple[str, ...]) -> Script:
    """Grasp each charger and insert it, in `order`, filling the strip from socket 0."""
    strip = strip_block(state.config)
    steps: list[ScriptStep] = []
    for slot, charger in enumerate(order):
        body = f"charger_{charger}"
        name = task.charger_name(state.config, charger)
        grasp = partial(pick_up, body=body, grasp_height=GRASP_HEIGHT[charger])
        insert = partial(lower_into, body=body, xy=strip.socket_xy(slot), floor_z=FLOOR_Z)
        steps += [
            ScriptStep(f"grasp({name})", grasp),
            ScriptStep(f"insert({name}, strip socket {slot})", insert),
        ]
    return Script(tuple(steps), settle_ticks=SETTLE_TICKS)


def run_insertion(
    task: PlugInsertionTask,
    state: State,
    order: tuple[str, ...],
    rng: np.random.Generator,
    style: OperatorStyle | None = None,
    on_tick: TickHook | None = None,
    on_keyframe: KeyframeHook | None = None,
) -> Teleoperator:
    op = Teleoperator(task, state, rng, style or OperatorStyle(), on_tick, on_keyframe=on_keyframe)
    run_steps(op, insertion_script(task, state, order))
    return op


def scripted_actions(
    config_name: str, seed: int, order: tuple[str, ...], style: OperatorStyle | None = None
) -> tuple[np.ndarray, State]:
    """The actions a scripted operator sends for `order`, and the state it ended in."""
    from sim.core.tasks import load_task

    task = load_task(PlugInsertionTask.name)
    assert isinstance(task, PlugInsertionTask)
    actions: list[np.ndarray] = []

    def keep(before: State, action: np.ndarray, after: State) -> None:
        actions.append(action)

    op = run_insertion(
        task,
        task.reset(seed, task.config(config_name)),
        order,
        np.random.default_rng(seed),
        style,
        on_tick=keep,
    )
    return np.stack(actions), op.state
