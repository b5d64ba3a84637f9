"""Persona stage: the persona robot of MASK (section 4.3.5) in a small cafe, with up to four
people in front of it, for the persona engine to express behaviours on.

An action is the robot's 20 joint position targets (waist yaw, pitch, roll; head yaw, roll,
pitch; right arm then left arm, 7 each) and its face: an index into the 12 facial
expressions (rounded; 0 neutral ... 11 nod head), shown on the head's screen. A command may
carry `people`: track id -> 17 x 3 COCO-17 keypoints in the robot frame, which pose the
kinematic people until a command carries `people` again. The stage has no success or
failure set: its outcome stays running (it never times out).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any, ClassVar

import mujoco
import numpy as np

from shared.models.persona import FACES
from sim.core.persona.command_people import parse_people
from sim.core.persona.face_screen import show_face
from sim.core.persona.people import MAX_PEOPLE, PeopleBinding, add_people, assign_slots
from sim.core.persona.robot import PersonaRobot
from sim.core.physics.control import SUBSTEPS
from sim.core.tasks.task import ROBOT_PREFIX, Outcome, State, Task, TaskConfig, body_pose

CAFE_FURNITURE = ("counter", "counter_top", "menu_board")
CONFIGS = {
    "cafe": TaskConfig(
        "cafe", "seen", "express the persona to the people in front of the robot", {}
    ),
    "room": TaskConfig(
        "room", "seen", "express the persona to the people in front of the robot", {"bare": True}
    ),
}


class StageBinding:
    """Ids of the persona robot's joints, servos, screens and people in a compiled model."""

    def __init__(self, model: mujoco.MjModel, robot: PersonaRobot) -> None:
        joints = [model.joint(ROBOT_PREFIX + j).id for j in robot.arm_joints]
        self.qpos_adr = np.array([model.jnt_qposadr[j] for j in joints])
        self.qvel_adr = np.array([model.jnt_dofadr[j] for j in joints])
        self.actuators = np.array(
            [model.actuator(ROBOT_PREFIX + "act_" + j).id for j in robot.arm_joints]
        )
        self.screens = [model.geom(ROBOT_PREFIX + g).id for g in robot.face_geoms]
        self.face_site = model.site(ROBOT_PREFIX + robot.eef_site).id
        self.people = PeopleBinding(model)


class PersonaStageTask(Task):
    name = "persona_stage"
    scene_file = Path(__file__).with_name("scene.xml")
    robot_name = "gr1_persona"
    max_ticks = 0
    extra_observation_keys = ("face", "people")
    cameras = {"scene": "scene", "front": "front"}  # front: the robot up close
    robot: PersonaRobot
    _bindings: ClassVar[dict[int, StageBinding]] = {}

    def configs(self) -> dict[str, TaskConfig]:
        return CONFIGS

    def objects(self, config: TaskConfig) -> list[str]:
        return [f"person_{slot}_torso" for slot in range(MAX_PEOPLE)]

    def build_spec(self, config: TaskConfig) -> mujoco.MjSpec:
        spec = super().build_spec(config)
        add_people(spec)
        return spec

    def customize(self, spec: mujoco.MjSpec, config: TaskConfig) -> None:
        if config.params.get("bare"):
            for name in CAFE_FURNITURE:
                spec.delete(spec.geom(name))
            for name in ("table_0", "table_1"):
                spec.delete(spec.body(name))

    def binding(self, model: mujoco.MjModel) -> StageBinding:
        # Models are cached per config, so their ids are stable keys.
        if id(model) not in self._bindings:
            self._bindings[id(model)] = StageBinding(model, self.robot)
        return self._bindings[id(model)]

    def reset(self, seed: int, config: TaskConfig | None = None) -> State:
        config = config or self.default_config()
        model = self.model(config)
        data = mujoco.MjData(model)
        binding = self.binding(model)
        data.qpos[binding.qpos_adr] = self.robot.home
        data.ctrl[binding.actuators] = self.robot.home
        binding.people.show(data, {})
        mujoco.mj_forward(model, data)
        return State(
            task=self.name,
            config=config,
            seed=seed,
            model=model,
            data=data,
            tick=0,
            arm_target=self.robot.home.copy(),
            gripper=0.0,
            outcome=Outcome(),
            info={"people": {}},
        )

    def step(self, state: State, action: np.ndarray) -> State:
        """One 20 Hz tick: joint targets through the limiter, the face rounded to an index."""
        (row,) = self.limiter.check_shape(action)
        limited = self.limiter.limit(row, state.arm_target)
        binding = self.binding(state.model)
        state.data.ctrl[binding.actuators] = limited.arm_target
        for _ in range(SUBSTEPS):
            mujoco.mj_step(state.model, state.data)
        return replace(
            state,
            tick=state.tick + 1,
            arm_target=limited.arm_target,
            gripper=float(round(limited.channel)),
            clamped=limited.clamped,
            rate_limited=limited.rate_limited,
        )

    def hold(self, state: State) -> State:
        q = state.data.qpos[self.binding(state.model).qpos_adr].copy()
        return replace(state, arm_target=q)

    def observe(self, state: State) -> dict[str, Any]:
        binding = self.binding(state.model)
        d = state.data
        slots: Mapping[str, int] = state.info.get("people", {})
        return {
            "qpos": d.qpos[binding.qpos_adr].copy(),
            "qvel": d.qvel[binding.qvel_adr].copy(),
            "gripper": np.float64(state.gripper),
            "gripper_opening": np.float64(0.0),
            "eef_pos": d.site_xpos[binding.face_site].copy(),
            "objects": {
                name: body_pose(state.model, d, name) for name in self.objects(state.config)
            },
            "face": FACES[int(state.gripper)],
            "people": sorted(slots, key=int),
        }

    def parse_command_fields(self, payload: Mapping[str, Any]) -> dict[str, Any]:
        return {"people": parse_people(payload["people"])} if "people" in payload else {}

    def apply_command_fields(self, state: State, fields: Mapping[str, Any]) -> State:
        if "people" not in fields:
            return state
        people: Mapping[str, np.ndarray] = fields["people"]
        slots = assign_slots(state.info.get("people", {}), sorted(people, key=int))
        binding = self.binding(state.model)
        binding.people.show(state.data, {slots[t]: points for t, points in people.items()})
        mujoco.mj_kinematics(state.model, state.data)
        return replace(state, info={**state.info, "people": slots})

    def prepare_scene(self, state: State, scene: mujoco.MjvScene) -> None:
        show_face(scene, self.binding(state.model).screens, int(state.gripper))
