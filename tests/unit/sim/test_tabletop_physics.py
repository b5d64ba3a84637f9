"""The tabletop task's success and failure sets, reached by real physics: a scripted
pick-and-place through IK succeeds; dropping the block into the wrong bowl fails."""

import numpy as np

from sim.core.kinematics import ArmIK, down_orientation
from sim.core.tasks import load_task
from sim.core.tasks.base import State


def _pick_and_place(state: State, block: str, bowl: str) -> State:
    task = load_task("tabletop")
    ik = ArmIK(state.model, task.binding(state.model))
    objects = task.observe(state)["objects"]
    b, w = objects[block][:3], objects[bowl][:3]
    qw, qz = objects[block][3], objects[block][6]
    yaw = (2 * np.arctan2(qz, qw) + np.pi / 4) % (np.pi / 2) - np.pi / 4
    q = state.arm_target
    plan = [
        ((b[0], b[1], b[2] + 0.12), 0, 30),
        ((b[0], b[1], b[2] + 0.005), 0, 30),
        ((b[0], b[1], b[2] + 0.005), 1, 15),
        ((b[0], b[1], 0.17), 1, 30),
        ((w[0], w[1], 0.15), 1, 40),
        ((w[0], w[1], 0.07), 1, 30),
        ((w[0], w[1], 0.07), 0, 15),
        ((w[0], w[1], 0.2), 0, 30),
    ]
    for pos, grip, ticks in plan:
        goal, err = ik.solve(q, np.array(pos), down_orientation(yaw))
        assert err < 1e-3
        for i in range(ticks):
            alpha = min(1.0, (i + 1) / (ticks * 0.7))
            state = task.step(state, np.append(q + (goal - q) * alpha, grip))
        q = goal
        if state.outcome.done:
            break
    return state


def test_placing_the_instructed_block_in_the_instructed_bowl_succeeds() -> None:
    task = load_task("tabletop")
    state = task.reset(seed=3, config=task.config("red-in-yellow"))
    names = task.names(state.config)
    final = _pick_and_place(state, names["red block"], names["yellow bowl"])
    assert final.outcome.status == "success", final.outcome


def test_placing_it_in_another_bowl_fails() -> None:
    task = load_task("tabletop")
    state = task.reset(seed=3, config=task.config("red-in-yellow"))
    names = task.names(state.config)
    final = _pick_and_place(state, names["red block"], names["cyan bowl"])
    assert final.outcome.status == "failure"
    assert "cyan bowl" in final.outcome.reason
