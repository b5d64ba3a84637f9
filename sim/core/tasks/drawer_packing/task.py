"""Drawer packing (section 3.5.1, App. B.0.2): put the target can (spam or salmon) into the
open top drawer, where a distractor (a box or a can) already stands, and close the drawer.

PICK (lift the distractor out onto the table), PUSH (shove it to the back of the drawer,
under the cabinet) and LEAVE (place the can beside it) are all physically possible; which
works depends on contact: a can that ends up on or against the distractor stands too high
and jams the drawer under the cabinet's top panel.

Configs: 16 seen (4 cabinet placements x distractor box/can x target spam/salmon) and 4
unseen (distractor colour, and a distractor type never seen: a bottle).
G: the target lies inside the drawer and the drawer is closed. F: an object leaves the
table, the target is left outside the drawer, the drawer is pushed but stays open (jammed),
or the time runs out.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from sim.core.scene_graph.graph import Entity, Relation
from sim.core.tasks.base import ManipulationTask, Outcome, State, TaskConfig
from sim.core.tasks.placement import set_free_body

OPEN = 0.16
CLOSED_BELOW = 0.012
PLACEMENTS = {
    "centre": (0.68, 0.0),
    "left": (0.68, 0.12),
    "right": (0.68, -0.12),
    "near": (0.64, 0.0),
}


@dataclass(frozen=True)
class ItemShape:
    kind: str  # box (half sizes x, y, z) or cylinder (radius, half height)
    size: tuple[float, float, float]
    rgba: tuple[float, float, float, float]

    @property
    def height(self) -> float:
        return 2 * (self.size[2] if self.kind == "box" else self.size[1])

    @property
    def half_width(self) -> float:
        """Half extent across the drawer (y), where the fingers close."""
        return self.size[1] if self.kind == "box" else self.size[0]


DISTRACTORS = {
    "box": ItemShape("box", (0.05, 0.035, 0.035), (0.85, 0.55, 0.2, 1)),
    "can": ItemShape("cylinder", (0.03, 0.0375, 0), (0.7, 0.7, 0.72, 1)),
    "bottle": ItemShape("cylinder", (0.022, 0.045, 0), (0.2, 0.6, 0.3, 1)),
}
TARGETS = {
    "spam": ItemShape("box", (0.045, 0.025, 0.03), (0.25, 0.4, 0.75, 1)),
    "salmon": ItemShape("cylinder", (0.034, 0.02, 0), (0.9, 0.45, 0.45, 1)),
}
LOOSE_TICKS = 10
JAM_TICKS = 30


def _config(
    name: str,
    split: str,
    placement: str,
    distractor: str,
    target: str,
    distractor_rgba: list[float] | None = None,
) -> TaskConfig:
    return TaskConfig(
        name=name,
        split=split,
        instruction=f"put the {target} can in the top drawer and close it",
        params={
            "cabinet_xy": PLACEMENTS[placement],
            "distractor": distractor,
            "target": target,
            "distractor_rgba": tuple(distractor_rgba or DISTRACTORS[distractor].rgba),
        },
    )


def _catalogue() -> dict[str, TaskConfig]:
    configs = [
        _config(f"{placement}-{distractor}-{target}", "seen", placement, distractor, target)
        for placement in PLACEMENTS
        for distractor in ("box", "can")
        for target in ("spam", "salmon")
    ]
    configs += [
        _config(
            "unseen-colour-box-spam", "unseen_colour", "centre", "box", "spam", [0.3, 0.3, 0.9, 1]
        ),
        _config(
            "unseen-colour-can-salmon", "unseen_colour", "left", "can", "salmon", [0.9, 0.2, 0.6, 1]
        ),
        _config("unseen-type-bottle-spam", "unseen_type", "centre", "bottle", "spam"),
        _config("unseen-type-bottle-salmon", "unseen_type", "right", "bottle", "salmon"),
    ]
    return {c.name: c for c in configs}


CONFIGS = _catalogue()


def _shape(geom: mujoco.MjsGeom, shape: ItemShape, rgba: tuple[float, ...]) -> None:
    geom.type = mujoco.mjtGeom.mjGEOM_BOX if shape.kind == "box" else mujoco.mjtGeom.mjGEOM_CYLINDER
    geom.size = list(shape.size)
    geom.rgba = list(rgba)


class DrawerPackingTask(ManipulationTask):
    name = "drawer_packing"
    scene_file = Path(__file__).with_name("scene.xml")
    max_ticks = 1800

    def configs(self) -> dict[str, TaskConfig]:
        return CONFIGS

    def objects(self, config: TaskConfig) -> list[str]:
        return ["target", "distractor", "drawer"]

    def customize(self, spec: mujoco.MjSpec, config: TaskConfig) -> None:
        spec.body("cabinet").pos = [*config.params["cabinet_xy"], 0.0]
        _shape(
            spec.geom("distractor"),
            DISTRACTORS[config.params["distractor"]],
            config.params["distractor_rgba"],
        )
        target = TARGETS[config.params["target"]]
        _shape(spec.geom("target"), target, target.rgba)

    def drawer_opening(self, state: State) -> float:
        joint = state.model.joint("drawer_slide")
        return float(state.data.qpos[joint.qposadr[0]])

    def interior(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """World xy bounds (low, high) of the drawer's inside, where it is now."""
        m, d = state.model, state.data
        centre = d.xpos[m.body("drawer").id][:2]
        return centre - np.array([0.105, 0.09]), centre + np.array([0.1, 0.09])

    def place_objects(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        config: TaskConfig,
        rng: np.random.Generator,
    ) -> None:
        data.qpos[model.joint("drawer_slide").qposadr[0]] = OPEN
        cx, cy = config.params["cabinet_xy"]
        # The drawer's exposed part spans x in [cx - 0.27, cx - 0.12] once open.
        dx = cx - 0.21 + rng.uniform(-0.015, 0.015)
        dy = cy + rng.uniform(-0.03, 0.03)
        height = DISTRACTORS[config.params["distractor"]].height
        set_free_body(
            model,
            data,
            "distractor",
            np.array([dx, dy, 0.02 + height / 2]),
            yaw=rng.uniform(-0.3, 0.3),
        )
        side = -1.0 if cy >= 0 else 1.0  # the can stands beside the cabinet, on the open side
        tx = 0.42 + rng.uniform(-0.03, 0.03)
        ty = cy + side * (0.2 + rng.uniform(0.0, 0.04))
        t_height = TARGETS[config.params["target"]].height
        set_free_body(
            model,
            data,
            "target",
            np.array([tx, ty, t_height / 2 + 0.001]),
            yaw=rng.uniform(-0.2, 0.2),
        )

    def _inside(self, state: State, body: str) -> bool:
        low, high = self.interior(state)
        p = state.data.xpos[state.model.body(body).id]
        return bool(np.all(p[:2] > low) and np.all(p[:2] < high) and p[2] < 0.1)

    def evaluate(self, state: State) -> tuple[Outcome, Mapping[str, Any]]:
        m, d = state.model, state.data
        for body in ("target", "distractor"):
            if d.xpos[m.body(body).id][2] < -0.05:
                return Outcome("failure", f"the {body} fell off the table"), {}
        opening = self.drawer_opening(state)
        inside = self._inside(state, "target")
        held = self.grasped(state, "target")
        previous = state.info
        loose = (
            previous.get("loose_ticks", 0) + 1
            if not (inside or held) and previous.get("target_moved", False)
            else 0
        )
        moved = previous.get("target_moved", False) or held
        # Jammed: the robot is pushing the drawer front, it is not closed and does not move.
        pushing = self._robot_touches(state, ("drawer_front", "drawer_handle"))
        still = abs(d.qvel[m.joint("drawer_slide").dofadr[0]]) < 2e-3
        stuck = (
            previous.get("stuck_ticks", 0) + 1
            if pushing and still and opening > CLOSED_BELOW
            else 0
        )
        info = {
            "drawer_opening": opening,
            "target_inside": inside,
            "loose_ticks": loose,
            "target_moved": moved,
            "stuck_ticks": stuck,
        }
        if inside and opening < CLOSED_BELOW and not held:
            return Outcome(
                "success", f"the {state.config.params['target']} can is in the closed drawer"
            ), info
        if loose >= LOOSE_TICKS:
            return Outcome("failure", "the target was left outside the drawer"), info
        if stuck >= JAM_TICKS:
            return Outcome("failure", f"the drawer jammed {opening:.3f} m open"), info
        return Outcome(), info

    def _robot_touches(self, state: State, geoms: tuple[str, ...]) -> bool:
        m, d = state.model, state.data
        targets = {m.geom(g).id for g in geoms}
        robot_root = m.body_rootid[m.body("robot/link0").id]
        for contact in d.contact[: d.ncon]:
            for mine, other in ((contact.geom1, contact.geom2), (contact.geom2, contact.geom1)):
                if other in targets and m.body_rootid[m.geom_bodyid[mine]] == robot_root:
                    return True
        return False

    def scene_entities(self, state: State) -> list[Entity]:
        params = state.config.params
        return [
            Entity(f"{params['target']} can", "object", body="target"),
            Entity(params["distractor"], "object", body="distractor"),
            Entity("drawer", "fixture", body="drawer"),
        ]

    def scene_relations(self, state: State) -> list[Relation]:
        params = state.config.params
        relations = []
        for name, body in (
            (f"{params['target']} can", "target"),
            (params["distractor"], "distractor"),
        ):
            if self._inside(state, body):
                relations.append(Relation(name, "inside", "drawer"))
            elif state.data.xpos[state.model.body(body).id][2] < 0.1:
                relations.append(Relation(name, "on", "table"))
        if self.drawer_opening(state) < CLOSED_BELOW:
            relations.append(Relation("drawer", "is", "closed"))
        return relations
