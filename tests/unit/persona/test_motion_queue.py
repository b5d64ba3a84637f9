"""The motion queue between the behaviour selection and the persona robot."""

from __future__ import annotations

import numpy as np

from shared.conventions import CONTROL_HZ
from sim.core.persona.action_library import library
from sim.core.persona.motion_queue import MotionQueue


def test_a_new_state_starts_with_an_in_between_inside_the_velocity_limits() -> None:
    lib = library()
    queue = MotionQueue(lib)
    assert queue.set("wave hand big", "smile", 3)
    first = queue.take(10)
    assert np.all(first[:, -1] == 1.0)  # smile's channel value
    queue.set("hide away", "scared", 0)
    actions = queue.take(200)
    joints = np.vstack([first[-1:, :-1], actions[:, :-1]])
    speed = np.abs(np.diff(joints, axis=0)) * CONTROL_HZ
    assert np.all(speed <= lib.robot.velocity_limit * 1.0001)
    assert np.all(actions[:, -1] == 4.0)  # scared


def test_an_unchanged_decision_keeps_the_motion_going_and_a_held_state_repeats() -> None:
    lib = library()
    queue = MotionQueue(lib)
    queue.set("yawn", "yawn", 2)
    taken = queue.take(5)
    assert not queue.set("yawn", "yawn", 2)
    length = len(lib.trajectory("yawn", 2))
    more = queue.take(3 * length)  # longer than the motion: it plays again
    assert len(more) == 3 * length and np.allclose(queue.target, more[-1, :-1])
    assert len(taken) == 5
