"""Scripted demonstrations of drawer packing with the three strategies of App. B.0.2:
PICK the distractor out onto the table, PUSH it to the back of the drawer, or LEAVE it and
place the can beside it; then put the target can in and push the drawer shut. The physics
decides the outcome."""

from __future__ import annotations

import numpy as np

from sim.demos.skills import CARRY_Z, pick_up, place_at, push
from sim.demos.teleop import KeyframeHook, OperatorStyle, Teleoperator, TickHook
from sim.tasks.base import State
from sim.tasks.drawer_packing.task import (
    DISTRACTORS,
    OPEN,
    TARGETS,
    DrawerPackingTask,
)

STRATEGIES = ("pick", "push", "leave")
DRAWER_FLOOR_Z = 0.02
SETTLE_TICKS = 20


def _clear_pick(op: Teleoperator, task: DrawerPackingTask) -> bool:
    cy = op.state.config.params["cabinet_xy"][1]
    # Beside the drawer, on the side away from where the target can stands.
    side = 1.0 if cy >= 0 else -1.0
    spot = np.array([0.45, cy + side * 0.19])
    name = op.state.config.params["distractor"]
    op.begin(f"pick({name})")
    if not pick_up(op, "distractor", 0.0):
        return False
    op.begin(f"place({name}, table)")
    return place_at(op, "distractor", spot, DISTRACTORS[name].height / 2 + 0.002)


def _push_side(op: Teleoperator, task: DrawerPackingTask) -> float:
    """+1 or -1: the distractor is pushed towards the drawer wall nearer to it."""
    low, high = task.interior(op.state)
    return 1.0 if op.pose("distractor")[1] >= (low[1] + high[1]) / 2 else -1.0


def _clear_push(op: Teleoperator, task: DrawerPackingTask) -> bool:
    """Shove the distractor sideways against the nearer wall (the drawer's joint runs along
    x, so a sideways push cannot drag it shut)."""
    d = op.pose("distractor")
    low, high = task.interior(op.state)
    side = _push_side(op, task)
    half = _half_width(op)
    wall = high[1] if side > 0 else low[1]
    start = np.array([d[0], d[1] - side * (half + 0.018), 0.065])
    end = np.array([d[0], wall - side * (2 * half + 0.016), 0.065])
    op.begin(f"push({op.state.config.params['distractor']})")
    return push(op, start, end)


def _half_width(op: Teleoperator) -> float:
    return DISTRACTORS[op.state.config.params["distractor"]].half_width


def _target_spot(op: Teleoperator, task: DrawerPackingTask, strategy: str) -> np.ndarray:
    low, high = task.interior(op.state)
    cabinet_front = op.state.config.params["cabinet_xy"][0] - 0.12
    x = (low[0] + min(high[0], cabinet_front)) / 2
    centre_y = (low[1] + high[1]) / 2
    if strategy == "pick":
        return np.array([x, centre_y])
    d = op.pose("distractor")
    if strategy == "push":  # the side the distractor was pushed away from
        return np.array([x, centre_y - _push_side(op, task) * 0.05])
    # Packed tight beside the distractor, on the side with more room: an operator leaves a
    # few millimetres, so an imprecise placement lands the can against or on the distractor.
    room_left, room_right = high[1] - d[1], d[1] - low[1]
    side = 1.0 if room_left >= room_right else -1.0
    target_half = TARGETS[op.state.config.params["target"]].half_width
    return np.array([x, d[1] + side * (_half_width(op) + target_half + 0.004)])


def _close_drawer(op: Teleoperator, task: DrawerPackingTask) -> bool:
    cx, cy = op.state.config.params["cabinet_xy"]
    front = cx - 0.145 - task.drawer_opening(op.state) - 0.03
    op.begin("close(drawer)")
    return push(
        op, np.array([front, cy, 0.065]), np.array([cx - 0.145 - 0.01, cy, 0.065])
    ) and op.move([0.4, cy, CARRY_Z], ticks=15)


def run_packing(
    task: DrawerPackingTask,
    state: State,
    strategy: str,
    rng: np.random.Generator,
    style: OperatorStyle | None = None,
    on_tick: TickHook | None = None,
    on_keyframe: KeyframeHook | None = None,
) -> Teleoperator:
    if strategy not in STRATEGIES:
        raise ValueError(f"unknown strategy {strategy!r}; known: {', '.join(STRATEGIES)}")
    # Fingers across y: the hand then spans the drawer's width above its walls instead of
    # reaching over the drawer front, which it would push shut.
    op = Teleoperator(
        task, state, rng, style or OperatorStyle(), on_tick, yaw=np.pi / 2, on_keyframe=on_keyframe
    )
    clear = {"pick": _clear_pick, "push": _clear_push}.get(strategy)
    if clear is not None and not clear(op, task):
        return op
    target = TARGETS[state.config.params["target"]]
    can = f"{state.config.params['target']} can"
    spot = _target_spot(op, task, strategy)
    op.begin(f"grasp({can})")
    if not pick_up(op, "target", 0.0):
        return op
    op.begin(f"put({can}, drawer)")
    if not place_at(op, "target", spot, DRAWER_FLOOR_Z + target.height / 2):
        return op
    if _close_drawer(op, task):
        op.wait(SETTLE_TICKS)
    return op


__all__ = ["OPEN", "STRATEGIES", "run_packing"]
