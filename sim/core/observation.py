"""Task state -> the wire's observation and outcome models.

`ObservationPublic` holds what every task observes, and the persona stage's `face` and
`people` (null for the other tasks); in the stream's observation frames a task's extra
keys travel beside the common ones, and other tasks' frames do not carry them."""

from __future__ import annotations

from typing import Any

from shared.conventions import CONTROL_HZ
from shared.models.sim import ObjectPose, ObservationPublic, OutcomePublic
from sim.core.tasks.task import State, Task

OBSERVATION_KEYS = [
    "tick",
    "time_s",
    "qpos",
    "qvel",
    "gripper",
    "gripper_opening",
    "eef_pos",
    "objects",
    "arm_target",
    "clamped",
    "rate_limited",
    "outcome",
]


def outcome_public(state: State) -> OutcomePublic:
    return OutcomePublic(status=state.outcome.status, reason=state.outcome.reason, tick=state.tick)


def observation_keys(task: Task) -> list[str]:
    return [*OBSERVATION_KEYS, *task.extra_observation_keys]


def observation_frame(task: Task, state: State) -> dict[str, Any]:
    """The observation as the stream sends it: the common keys, then the task's extra ones."""
    obs = task.observe(state)
    frame = _public(state, obs).model_dump(exclude={"face", "people"})
    frame.update({key: obs[key] for key in task.extra_observation_keys})
    return frame


def observation_public(task: Task, state: State) -> ObservationPublic:
    obs = task.observe(state)
    extra = {k: obs[k] for k in task.extra_observation_keys if k in ObservationPublic.model_fields}
    return _public(state, obs).model_copy(update=extra)


def _public(state: State, obs: dict[str, Any]) -> ObservationPublic:
    return ObservationPublic(
        tick=state.tick,
        time_s=state.tick / CONTROL_HZ,
        qpos=obs["qpos"].tolist(),
        qvel=obs["qvel"].tolist(),
        gripper=float(obs["gripper"]),
        gripper_opening=float(obs["gripper_opening"]),
        eef_pos=obs["eef_pos"].tolist(),
        objects={
            name: ObjectPose(position=pose[:3].tolist(), quaternion=pose[3:].tolist())
            for name, pose in obs["objects"].items()
        },
        arm_target=state.arm_target.tolist(),
        clamped=state.clamped,
        rate_limited=state.rate_limited,
        outcome=outcome_public(state),
    )
