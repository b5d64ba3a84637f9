"""The task interface (MuJoCo Playground's shape): `default_config()`, `reset(seed, config)
-> State`, `step(state, action) -> State`, plus an explicit success set G and failure set F
(section 3.3.4): an episode ends on its first entry to either.

`State` is a frozen record of one moment. Its `data` (the MjData) is advanced in place by
`step` for speed, so a caller that wants to keep a moment takes `state.snapshot()`.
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

from sim.core.physics.control import PHYSICS_TIMESTEP, SUBSTEPS, ActionLimiter
from sim.core.robots import RobotModel, load_robot
from sim.core.scene_graph.graph import Entity, Relation

Status = Literal["running", "success", "failure"]
ROBOT_PREFIX = "robot/"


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
    arm_target: np.ndarray
    gripper: float
    outcome: Outcome
    clamped: bool = False
    rate_limited: bool = False
    info: Mapping[str, Any] = field(default_factory=dict)

    def snapshot(self) -> State:
        return replace(self, data=copy.copy(self.data), arm_target=self.arm_target.copy())


class RobotBinding:
    """Ids of the robot's joints, actuators and sites inside a composed task model."""

    def __init__(self, model: mujoco.MjModel, robot: RobotModel) -> None:
        self.robot = robot
        joint_ids = [model.joint(ROBOT_PREFIX + j).id for j in robot.arm_joints]
        self.qpos_adr = np.array([model.jnt_qposadr[j] for j in joint_ids])
        self.qvel_adr = np.array([model.jnt_dofadr[j] for j in joint_ids])
        self.arm_actuators = np.array(
            [model.actuator(ROBOT_PREFIX + "act_" + j).id for j in robot.arm_joints]
        )
        self.gripper_actuators = np.array(
            [model.actuator(ROBOT_PREFIX + a).id for a in robot.gripper_actuators]
        )
        self.eef_site = model.site(ROBOT_PREFIX + robot.eef_site).id
        self.pad_geoms = frozenset(model.geom(ROBOT_PREFIX + g).id for g in robot.pad_geoms)
        self.open = np.array(robot.gripper_ctrl_open)
        self.closed = np.array(robot.gripper_ctrl_closed)
        finger_joints = [model.actuator_trnid[a, 0] for a in self.gripper_actuators]
        self.finger_qpos_adr = np.array([model.jnt_qposadr[j] for j in finger_joints])

    def apply(self, data: mujoco.MjData, arm_target: np.ndarray, gripper: float) -> None:
        data.ctrl[self.arm_actuators] = arm_target
        data.ctrl[self.gripper_actuators] = self.open + gripper * (self.closed - self.open)

    def arm_qpos(self, data: mujoco.MjData) -> np.ndarray:
        return data.qpos[self.qpos_adr].copy()

    def gripper_opening(self, data: mujoco.MjData) -> float:
        """Finger gap in metres (0 closed, 0.08 fully open)."""
        return float(np.abs(data.qpos[self.finger_qpos_adr]).sum())


def body_pose(model: mujoco.MjModel, data: mujoco.MjData, body: str) -> np.ndarray:
    """[x, y, z, qw, qx, qy, qz] of a body in the world frame."""
    b = model.body(body).id
    return np.concatenate([data.xpos[b], data.xquat[b]])


class ManipulationTask(ABC):
    """Base of the arm tasks: composes robot and scene, runs the control loop, observes.

    A subclass supplies `name`, `scene_file` (MJCF beside its module), `configs()`,
    `customize(spec, config)`, `place_objects(...)`, `evaluate(...)` and `objects`.
    """

    name: ClassVar[str]
    scene_file: ClassVar[Path]
    robot_name: ClassVar[str] = "panda"
    max_ticks: ClassVar[int] = 1200  # 60 s at 20 Hz: then the episode fails by timeout

    def __init__(self) -> None:
        self.robot = load_robot(self.robot_name)
        self.limiter = ActionLimiter(self.robot)
        self._bindings: dict[int, RobotBinding] = {}

    # -- what a subclass provides ------------------------------------------------------
    @abstractmethod
    def configs(self) -> dict[str, TaskConfig]:
        """Every named config, seen and unseen."""

    @abstractmethod
    def customize(self, spec: mujoco.MjSpec, config: TaskConfig) -> None:
        """Edit the scene for this config (colours, shapes, placements)."""

    @abstractmethod
    def place_objects(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        config: TaskConfig,
        rng: np.random.Generator,
    ) -> None:
        """Set the initial object poses (qpos of free joints) for this seed."""

    @abstractmethod
    def evaluate(self, state: State) -> tuple[Outcome, Mapping[str, Any]]:
        """Whether the state is in G (success), F (failure) or neither, and task facts."""

    @abstractmethod
    def objects(self, config: TaskConfig) -> list[str]:
        """Names of the bodies that are the task's objects (observed, in scene graphs)."""

    @abstractmethod
    def scene_entities(self, state: State) -> list[Entity]:
        """What the scene graph names, with semantic names ("small charger")."""

    @abstractmethod
    def scene_relations(self, state: State) -> list[Relation]:
        """Task relations between named entities (inside, on, blocking)."""

    # -- the interface -------------------------------------------------------------------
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

    def binding(self, model: mujoco.MjModel) -> RobotBinding:
        # Models are cached per config, so their ids are stable keys.
        key = id(model)
        if key not in self._bindings:
            self._bindings[key] = RobotBinding(model, self.robot)
        return self._bindings[key]

    def reset(self, seed: int, config: TaskConfig | None = None) -> State:
        config = config or self.default_config()
        model = self.model(config)
        data = mujoco.MjData(model)
        binding = self.binding(model)
        data.qpos[binding.qpos_adr] = self.robot.home
        rng = np.random.default_rng(seed)
        self.place_objects(model, data, config, rng)
        binding.apply(data, self.robot.home, 0.0)
        mujoco.mj_forward(model, data)
        # Let objects settle on their supports before the first command.
        for _ in range(SUBSTEPS * 4):
            mujoco.mj_step(model, data)
        state = State(
            task=self.name,
            config=config,
            seed=seed,
            model=model,
            data=data,
            tick=0,
            arm_target=self.robot.home.copy(),
            gripper=0.0,
            outcome=Outcome(),
        )
        outcome, info = self.evaluate(state)
        return replace(state, outcome=outcome, info=info)

    def step(self, state: State, action: np.ndarray) -> State:
        """One 20 Hz tick. A finished episode does not move any more."""
        if state.outcome.done:
            return state
        (row,) = self.limiter.check_shape(action)
        limited = self.limiter.limit(row, state.arm_target)
        binding = self.binding(state.model)
        binding.apply(state.data, limited.arm_target, limited.gripper)
        for _ in range(SUBSTEPS):
            mujoco.mj_step(state.model, state.data)
        stepped = replace(
            state,
            tick=state.tick + 1,
            arm_target=limited.arm_target,
            gripper=limited.gripper,
            clamped=limited.clamped,
            rate_limited=limited.rate_limited,
        )
        outcome, info = self.evaluate(stepped)
        if not outcome.done and stepped.tick >= self.max_ticks:
            outcome = Outcome("failure", f"timeout after {self.max_ticks} ticks")
        return replace(stepped, outcome=outcome, info=info)

    def hold(self, state: State) -> State:
        """Safe hold: targets become the measured joint positions (zero velocity)."""
        q = self.binding(state.model).arm_qpos(state.data)
        return replace(state, arm_target=q)

    def observe(self, state: State) -> dict[str, Any]:
        binding = self.binding(state.model)
        d = state.data
        return {
            "qpos": binding.arm_qpos(d),
            "qvel": d.qvel[binding.qvel_adr].copy(),
            "gripper": np.float64(state.gripper),
            "gripper_opening": np.float64(binding.gripper_opening(d)),
            "eef_pos": d.site_xpos[binding.eef_site].copy(),
            "objects": {
                name: body_pose(state.model, d, name) for name in self.objects(state.config)
            },
        }

    def object_poses(self, state: State) -> np.ndarray:
        """(objects, 7) the objects' observed poses, in `objects` order (as recorded)."""
        observed = self.observe(state)["objects"]
        return np.stack([observed[o] for o in self.objects(state.config)]).astype(np.float32)

    def grasped(self, state: State, body: str) -> bool:
        """Both fingertip pads touch the body: it is held."""
        model, data = state.model, state.data
        binding = self.binding(model)
        # Vectorised over the contact list: the task evaluates grasps every tick, and a
        # Python loop over the contact structs was a fifth of a demonstration's time.
        pairs = data.contact.geom[: data.ncon]  # (ncon, 2) geom ids
        if not len(pairs):
            return False
        on_body = model.geom_bodyid[pairs] == model.body(body).id
        touching = set(pairs[:, 0][on_body[:, 1]].tolist()) | set(
            pairs[:, 1][on_body[:, 0]].tolist()
        )
        return binding.pad_geoms <= touching


@cache
def _compiled(task_type: type[ManipulationTask], config_name: str) -> mujoco.MjModel:
    task = task_type()
    return task.build_spec(task.config(config_name)).compile()
