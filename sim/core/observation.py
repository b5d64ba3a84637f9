"""Task state -> the wire's observation and outcome models."""

from __future__ import annotations

from shared.conventions import CONTROL_HZ
from shared.models.sim import ObjectPose, ObservationPublic, OutcomePublic
from sim.core.tasks.base import ManipulationTask, State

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


def observation_public(task: ManipulationTask, state: State) -> ObservationPublic:
    obs = task.observe(state)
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
