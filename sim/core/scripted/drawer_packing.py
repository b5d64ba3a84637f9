"""Scripted demonstrations of drawer packing with the three strategies of App. B.0.2:
PICK the distractor out onto the table, PUSH it to the back of the drawer, or LEAVE it and
place the can beside it; then put the target can in and push the drawer shut. The physics
decides the outcome."""

from __future__ import annotations

import numpy as np

from sim.core.scripted.skills import CARRY_Z, pick_up, place_at, push
from sim.core.scripted.steps import Script, ScriptStep, run_steps
from sim.core.scripted.teleop import KeyframeHook, OperatorStyle, Teleoperator, TickHook
from sim.core.tasks.base import State
from sim.core.tasks.drawer_packing.task import (
    DISTRACTORS,
    OPEN,
    TARGETS,
    DrawerPackingTask,
)

STRATEGIES = ("pick", "push", "leave")
DRAWER_FLOOR_Z = 0.02
SETTLE_TICKS = 20


def _table_spot(op: Teleoperator) -> np.ndarray:
    """Beside the drawer, on the side away from where the target can stands."""
    cy = op.state.config.params["cabinet_xy"][1]
    side = 1.0 if cy >= 0 else -1.0
    return np.array([0.45, cy + side * 0.19])


def _pick_distractor(op: Teleoperator) -> bool:
    return pick_up(op, "distractor", 0.0)


def _place_distractor(op: Teleoperator) -> bool:
    name = op.state.config.params["distractor"]
    return place_at(op, "distractor", _table_spot(op), DISTRACTORS[name].height / 2 + 0.002)


def _push_side(op: Teleoperator, task: DrawerPackingTask) -> float:
    """+1 or -1: the distractor is pushed towards the drawer wall nearer to it."""
    low, high = task.interior(op.state)
    return 1.0 if op.pose("distractor")[1] >= (low[1] + high[1]) / 2 else -1.0


def _push_distractor(op: Teleoperator, task: DrawerPackingTask) -> bool:
    """Shove the distractor sideways against the nearer wall (the drawer's joint runs along
    x, so a sideways push cannot drag it shut)."""
    d = op.pose("distractor")
    low, high = task.interior(op.state)
    side = _push_side(op, task)
    half = _half_width(op)
    wall = high[1] if side > 0 else low[1]
    start = np.array([d[0], d[1] - side * (half + 0.018), 0.065])
    end = np.array([d[0], wall - side * (2 * half + 0.016), 0.065])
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
    return push(
        op, np.array([front, cy, 0.065]), np.array([cx - 0.145 - 0.01, cy, 0.065])
    ) and op.move([0.4, cy, CARRY_Z], ticks=15)


def packing_script(task: DrawerPackingTask, state: State, strategy: str) -> Script:
    """Clear the drawer by `strategy` (pick the distractor out, push it aside, or leave it),
    put the target can in, push the drawer shut. Fingers across y: the hand then spans the
    drawer's width above its walls instead of reaching over the drawer front, which it
    would push shut."""
    if strategy not in STRATEGIES:
        raise ValueError(f"unknown strategy {strategy!r}; known: {', '.join(STRATEGIES)}")
    distractor = state.config.params["distractor"]
    target = TARGETS[state.config.params["target"]]
    can = f"{state.config.params['target']} can"
    # Where the can goes is decided once the drawer is cleared, before the grasp (a takeover
    # that starts at the put decides it there).
    spot: list[np.ndarray] = []

    def grasp(op: Teleoperator) -> bool:
        spot[:] = [_target_spot(op, task, strategy)]
        return pick_up(op, "target", 0.0)

    def put(op: Teleoperator) -> bool:
        where = spot[0] if spot else _target_spot(op, task, strategy)
        return place_at(op, "target", where, DRAWER_FLOOR_Z + target.height / 2)

    clear = {
        "pick": [
            ScriptStep(f"pick({distractor})", _pick_distractor),
            ScriptStep(f"place({distractor}, table)", _place_distractor),
        ],
        "push": [ScriptStep(f"push({distractor})", lambda op: _push_distractor(op, task))],
        "leave": [],
    }[strategy]
    steps = [
        *clear,
        ScriptStep(f"grasp({can})", grasp),
        ScriptStep(f"put({can}, drawer)", put),
        ScriptStep("close(drawer)", lambda op: _close_drawer(op, task)),
    ]
    return Script(tuple(steps), yaw=np.pi / 2, settle_ticks=SETTLE_TICKS)


def run_packing(
    task: DrawerPackingTask,
    state: State,
    strategy: str,
    rng: np.random.Generator,
    style: OperatorStyle | None = None,
    on_tick: TickHook | None = None,
    on_keyframe: KeyframeHook | None = None,
) -> Teleoperator:
    script = packing_script(task, state, strategy)
    op = Teleoperator(
        task, state, rng, style or OperatorStyle(), on_tick, yaw=script.yaw, on_keyframe=on_keyframe
    )
    run_steps(op, script)
    return op


__all__ = ["OPEN", "STRATEGIES", "packing_script", "run_packing"]
