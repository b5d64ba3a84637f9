"""The manipulation tasks' base: an arm with a gripper in a scene of objects, with an
explicit success set G and failure set F (section 3.3.4): an episode ends on its first entry
to either. The generic interface (`Task`, `State`) lives in `sim.core.tasks.task`.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Mapping
from dataclasses import replace
from typing import Any, ClassVar

import mujoco
import numpy as np

from sim.core.physics.control import SUBSTEPS
from sim.core.robots import RobotModel
from sim.core.scene_graph.graph import Entity, Relation
from sim.core.tasks.task import (
    ROBOT_PREFIX,
    Outcome,
    State,
    Status,
    Task,
    TaskConfig,
    body_pose,
)

__all__ = [
    "ROBOT_PREFIX",
    "ManipulationTask",
    "Outcome",
    "RobotBinding",
    "State",
    "Status",
    "TaskConfig",
    "body_pose",
]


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


class ManipulationTask(Task):
    """Base of the arm tasks: composes robot and scene, runs the control loop, observes.

    A subclass supplies `name`, `scene_file` (MJCF beside its module), `configs()`,
    `customize(spec, config)`, `place_objects(...)`, `evaluate(...)` and `objects`.
    """

    robot_name: ClassVar[str] = "panda"
    max_ticks: ClassVar[int] = 1200  # 60 s at 20 Hz: then the episode fails by timeout

    cameras: ClassVar[Mapping[str, str]] = {"scene": "scene", "wrist": ROBOT_PREFIX + "eye_in_hand"}
    robot: RobotModel

    def __init__(self) -> None:
        super().__init__()
        if not isinstance(self.robot, RobotModel):
            raise TypeError(f"{self.name} needs a manipulator; {self.robot_name} is not one")
        self._bindings: dict[int, RobotBinding] = {}

    # -- what a subclass provides ------------------------------------------------------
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
    def scene_entities(self, state: State) -> list[Entity]:
        """What the scene graph names, with semantic names ("small charger")."""

    @abstractmethod
    def scene_relations(self, state: State) -> list[Relation]:
        """Task relations between named entities (inside, on, blocking)."""

    # -- the interface -------------------------------------------------------------------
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
        binding.apply(state.data, limited.arm_target, limited.channel)
        for _ in range(SUBSTEPS):
            mujoco.mj_step(state.model, state.data)
        stepped = replace(
            state,
            tick=state.tick + 1,
            arm_target=limited.arm_target,
            gripper=limited.channel,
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
