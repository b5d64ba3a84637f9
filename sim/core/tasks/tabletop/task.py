"""Tabletop blocks and bowls: pick the named block and place it in the named bowl.

Used for command-grounding demos (CLARA's pick-and-place robot, Appendix A): three blocks
and three bowls, colours per config, poses per seed. G: the instructed block rests inside
the instructed bowl, released. F: any object leaves the table, or the instructed block is
released inside another bowl.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from sim.core.scene_graph.graph import Entity, Relation
from sim.core.tasks.base import ManipulationTask, Outcome, State, TaskConfig
from sim.core.tasks.placement import scatter, set_free_body

COLOURS = {
    "red": [0.85, 0.15, 0.15, 1],
    "green": [0.2, 0.7, 0.25, 1],
    "blue": [0.15, 0.3, 0.85, 1],
    "yellow": [0.95, 0.85, 0.2, 1],
    "purple": [0.55, 0.25, 0.7, 1],
    "cyan": [0.2, 0.8, 0.85, 1],
    "orange": [1.0, 0.55, 0.1, 1],
    "white": [0.95, 0.95, 0.95, 1],
    "black": [0.1, 0.1, 0.1, 1],
}
BOWL_INNER_RADIUS = 0.048


def _config(
    name: str, split: str, blocks: list[str], bowls: list[str], block: str, bowl: str
) -> TaskConfig:
    return TaskConfig(
        name=name,
        split=split,
        instruction=f"put the {block} block in the {bowl} bowl",
        params={"blocks": blocks, "bowls": bowls, "block": block, "bowl": bowl},
    )


SEEN_BLOCKS, SEEN_BOWLS = ["red", "green", "blue"], ["yellow", "purple", "cyan"]
CONFIGS = {
    c.name: c
    for c in [
        *(
            _config(f"{b}-in-{w}", "seen", SEEN_BLOCKS, SEEN_BOWLS, b, w)
            for b, w in zip(SEEN_BLOCKS, SEEN_BOWLS, strict=True)
        ),
        _config(
            "unseen-colours",
            "unseen_colour",
            ["orange", "white", "black"],
            ["red", "green", "blue"],
            "orange",
            "blue",
        ),
    ]
}


class TabletopTask(ManipulationTask):
    name = "tabletop"
    scene_file = Path(__file__).with_name("scene.xml")
    max_ticks = 900

    def configs(self) -> dict[str, TaskConfig]:
        return CONFIGS

    def objects(self, config: TaskConfig) -> list[str]:
        return [f"block_{i}" for i in range(3)] + [f"bowl_{i}" for i in range(3)]

    @staticmethod
    def names(config: TaskConfig) -> dict[str, str]:
        """Semantic name ("red block") -> body name."""
        out = {f"{c} block": f"block_{i}" for i, c in enumerate(config.params["blocks"])}
        out.update({f"{c} bowl": f"bowl_{i}" for i, c in enumerate(config.params["bowls"])})
        return out

    def customize(self, spec: mujoco.MjSpec, config: TaskConfig) -> None:
        for i, colour in enumerate(config.params["blocks"]):
            spec.geom(f"block_{i}").rgba = COLOURS[colour]
        for i, colour in enumerate(config.params["bowls"]):
            for geom in spec.body(f"bowl_{i}").geoms:
                geom.rgba = COLOURS[colour]

    def place_objects(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        config: TaskConfig,
        rng: np.random.Generator,
    ) -> None:
        bowls = scatter(rng, 3, (0.45, 0.72), (-0.3, 0.3), 0.17)
        blocks = scatter(
            rng, 3, (0.38, 0.72), (-0.3, 0.3), 0.08, avoid=[b for b in bowls], tries=4000
        )
        for i, xy in enumerate(bowls):
            set_free_body(model, data, f"bowl_{i}", np.array([*xy, 0.004]))
        for i, xy in enumerate(blocks):
            set_free_body(
                model, data, f"block_{i}", np.array([*xy, 0.021]), yaw=rng.uniform(-np.pi, np.pi)
            )

    def _in_bowl(self, state: State, block: str, bowl: str) -> bool:
        d, m = state.data, state.model
        p, c = d.xpos[m.body(block).id], d.xpos[m.body(bowl).id]
        return bool(np.linalg.norm(p[:2] - c[:2]) < BOWL_INNER_RADIUS and p[2] < c[2] + 0.05)

    def evaluate(self, state: State) -> tuple[Outcome, Mapping[str, Any]]:
        m, d = state.model, state.data
        names = self.names(state.config)
        for body in self.objects(state.config):
            x, y, z = d.xpos[m.body(body).id]
            if z < -0.1 or not (0.15 < x < 0.95 and -0.6 < y < 0.6):
                return Outcome("failure", f"{body} fell off the table"), {}
        block = names[f"{state.config.params['block']} block"]
        target = names[f"{state.config.params['bowl']} bowl"]
        held = self.grasped(state, block)
        info = {"grasped": held}
        if held:
            return Outcome(), info
        if self._in_bowl(state, block, target):
            return Outcome(
                "success",
                f"{state.config.params['block']} block is in the "
                f"{state.config.params['bowl']} bowl",
            ), info
        for name, body in names.items():
            if name.endswith("bowl") and body != target and self._in_bowl(state, block, body):
                return Outcome("failure", f"block released in the {name}"), info
        return Outcome(), info

    def scene_entities(self, state: State) -> list[Entity]:
        return [
            Entity(name, "object", body=body) for name, body in self.names(state.config).items()
        ]

    def scene_relations(self, state: State) -> list[Relation]:
        names = self.names(state.config)
        blocks = {n: b for n, b in names.items() if n.endswith("block")}
        bowls = {n: b for n, b in names.items() if n.endswith("bowl")}
        relations = []
        for block_name, block in blocks.items():
            bowl = next((n for n, b in bowls.items() if self._in_bowl(state, block, b)), None)
            z = state.data.xpos[state.model.body(block).id][2]
            if bowl:
                relations.append(Relation(block_name, "inside", bowl))
            elif z < 0.03:
                relations.append(Relation(block_name, "on", "table"))
        return relations
