"""The task interface (MuJoCo Playground's shape): `default_config()`, `reset(seed, config)
-> State`, `step(state, action) -> State`, what the simulator service and the pipelines
need from every task, manipulation or not.

`State` is a frozen record of one moment. Its `data` (the MjData) is advanced in place by
`step` for speed, so a caller that wants to keep a moment takes `state.snapshot()`.

A task may take more than actions in a command (the persona stage takes the people in
front of the robot), put more on its observation, and dress a frame before it is drawn
(the persona's face): the hooks below do nothing by default.
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cache
from pathlib import Path
from typing import Any, ClassVar, Literal

import mujoco
import numpy as np

from sim.core.commands import CommandRefused
from sim.core.physics.control import PHYSICS_TIMESTEP, ActionLimiter
from sim.core.robots import JointRobot, load_robot

Status = Literal["running", "success", "failure"]
ROBOT_PREFIX = "robot/"
__all__ = ["ROBOT_PREFIX", "CommandRefused", "Outcome", "State", "Status", "Task", "TaskConfig"]


@dataclass(frozen=True)
class Outcome:
    status: Status = "running"
    reason: str = ""

    @property
    def done(self) -> bool:
        return self.status != "running"


@dataclass(frozen=True)
class TaskConfig:
    name: str
    split: str  # "seen" or the unseen split's name
    instruction: str
    params: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class State:
    task: str
    config: TaskConfig
    seed: int
    model: mujoco.MjModel
    data: mujoco.MjData
    tick: int
    arm_target: np.ndarray  # the joint targets in effect (after limits)
    gripper: float  # the channel in effect: the gripper command, or the face index
    outcome: Outcome
    clamped: bool = False
    rate_limited: bool = False
    info: Mapping[str, Any] = field(default_factory=dict)

    def snapshot(self) -> State:
        return replace(self, data=copy.copy(self.data), arm_target=self.arm_target.copy())


def body_pose(model: mujoco.MjModel, data: mujoco.MjData, body: str) -> np.ndarray:
    """[x, y, z, qw, qx, qy, qz] of a body in the world frame."""
    b = model.body(body).id
    return np.concatenate([data.xpos[b], data.xquat[b]])


class Task(ABC):
    """A scene with a robot in it, stepped at 20 Hz by joint targets and one channel."""

    name: ClassVar[str]
    scene_file: ClassVar[Path]
    robot_name: ClassVar[str]
    max_ticks: ClassVar[int]  # an episode fails by timeout after this many; 0: never
    # The service's camera names -> the scene's cameras; a missing one cannot be rendered.
    cameras: ClassVar[Mapping[str, str]] = {"scene": "scene"}
    # Observation keys past the common ones (`ObservationPublic`), sent on the stream.
    extra_observation_keys: ClassVar[tuple[str, ...]] = ()

    def __init__(self) -> None:
        self.robot: JointRobot = load_robot(self.robot_name)
        self.limiter = ActionLimiter(self.robot)

    @abstractmethod
    def configs(self) -> dict[str, TaskConfig]:
        """Every named config, seen and unseen."""

    @abstractmethod
    def objects(self, config: TaskConfig) -> list[str]:
        """Names of the bodies observed (and recorded) as the task's objects."""

    @abstractmethod
    def reset(self, seed: int, config: TaskConfig | None = None) -> State:
        """A new episode of `config` (the default config if None)."""

    @abstractmethod
    def step(self, state: State, action: np.ndarray) -> State:
        """One 20 Hz tick of one action (D values, already of the right shape)."""

    @abstractmethod
    def hold(self, state: State) -> State:
        """Safe hold: targets become the measured joint positions (zero velocity)."""

    @abstractmethod
    def observe(self, state: State) -> dict[str, Any]:
        """qpos, qvel, gripper, gripper_opening, eef_pos, objects, and the extra keys."""

    def customize(self, spec: mujoco.MjSpec, config: TaskConfig) -> None:  # noqa: B027
        """Edit the scene for this config (colours, shapes, placements); nothing here."""

    def default_config(self) -> TaskConfig:
        return next(iter(self.configs().values()))

    def config(self, name: str) -> TaskConfig:
        configs = self.configs()
        if name not in configs:
            known = ", ".join(configs)
            raise KeyError(f"unknown config {name!r} for task {self.name!r}; known: {known}")
        return configs[name]

    def model(self, config: TaskConfig) -> mujoco.MjModel:
        return _compiled(type(self), config.name)

    def build_spec(self, config: TaskConfig) -> mujoco.MjSpec:
        spec = mujoco.MjSpec.from_file(str(self.scene_file))
        spec.option.timestep = PHYSICS_TIMESTEP
        robot = load_robot(self.robot_name)
        spec.attach(robot.spec, site=spec.site("robot_base"), prefix=ROBOT_PREFIX)
        self.customize(spec, config)
        return spec

    def object_poses(self, state: State) -> np.ndarray:
        """(objects, 7) the objects' observed poses, in `objects` order (as recorded)."""
        observed = self.observe(state)["objects"]
        return np.stack([observed[o] for o in self.objects(state.config)]).astype(np.float32)

    # -- hooks of tasks that take, show or draw more than a manipulator -------------------
    def parse_command_fields(self, payload: Mapping[str, Any]) -> dict[str, Any]:
        """The command's task-specific fields, checked (`CommandRefused` names the field)."""
        return {}

    def apply_command_fields(self, state: State, fields: Mapping[str, Any]) -> State:
        """Put a command's checked fields into the state before its actions run."""
        return state

    def prepare_scene(self, state: State, scene: mujoco.MjvScene) -> None:  # noqa: B027
        """Dress a frame after `update_scene`, before it is drawn (state outside MjData)."""


@cache
def _compiled(task_type: type[Task], config_name: str) -> mujoco.MjModel:
    task = task_type()
    return task.build_spec(task.config(config_name)).compile()
