"""Plug insertion (section 3.5.1, Fig. 3.5, App. B.0.2): move the chargers from their dock
into the power strip, filling the strip from right to left.

Configs: 9 seen (3 strip placements x {3 sockets with the rectangular charger's flap towards
the next socket, 3 sockets with it away, 2 sockets}) and 3 unseen splits (novel charger
placement, unseen strip colour, unseen charger shape). Whether an order works follows from
the geometry: the flap of the rectangular charger covers the next socket from above.

G: every charger is in a strip socket and released. F: a charger falls off the table, or a
charger is left released outside any socket (a blocked or missed insertion) for 0.5 s, or
the time runs out.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from sim.core.scene_graph.graph import Entity, Relation
from sim.core.tasks.base import ManipulationTask, Outcome, State, TaskConfig
from sim.core.tasks.placement import set_free_body
from sim.core.tasks.plug_insertion.sockets import (
    HOLE_HALF,
    TOP_Z,
    SocketBlock,
    add_socket_block,
    in_socket,
)

CHARGERS = ("small", "round", "rectangular")
STRIP_SPACING = 0.065
DOCK_SPACING = 0.11
PLACEMENTS = {"left": (0.6, 0.14), "centre": (0.6, 0.0), "right": (0.6, -0.14)}
STRIP_WHITE = [0.93, 0.93, 0.9, 1.0]
DOCK_GREY = [0.45, 0.45, 0.47, 1.0]
LOOSE_TICKS = 10  # 0.5 s at 20 Hz


def _config(
    name: str,
    split: str,
    *,
    placement: str,
    sockets: int,
    flap: str,
    chargers: tuple[str, ...],
    dock: tuple[float, float] = (0.42, 0.0),
    strip_rgba: list[float] | None = None,
    shapes: Mapping[str, str] | None = None,
) -> TaskConfig:
    return TaskConfig(
        name=name,
        split=split,
        instruction="plug the chargers into the power strip, from right to left",
        params={
            "strip_xy": PLACEMENTS[placement],
            "sockets": sockets,
            "flap": flap,
            "chargers": list(chargers),
            "dock_xy": dock,
            "strip_rgba": strip_rgba or STRIP_WHITE,
            "shapes": dict(shapes or {}),
        },
    )


def _catalogue() -> dict[str, TaskConfig]:
    configs = []
    for placement in PLACEMENTS:
        configs += [
            _config(
                f"strip3-flap-next-{placement}",
                "seen",
                placement=placement,
                sockets=3,
                flap="next",
                chargers=CHARGERS,
            ),
            _config(
                f"strip3-flap-away-{placement}",
                "seen",
                placement=placement,
                sockets=3,
                flap="away",
                chargers=CHARGERS,
            ),
            _config(
                f"strip2-{placement}",
                "seen",
                placement=placement,
                sockets=2,
                flap="next",
                chargers=("small", "rectangular"),
            ),
        ]
    configs += [
        _config(
            "unseen-charger-placement",
            "unseen_placement",
            placement="centre",
            sockets=3,
            flap="next",
            chargers=CHARGERS,
            dock=(0.4, 0.27),
        ),
        _config(
            "unseen-strip-colour",
            "unseen_colour",
            placement="centre",
            sockets=3,
            flap="next",
            chargers=CHARGERS,
            strip_rgba=[0.8, 0.2, 0.2, 1.0],
        ),
        _config(
            "unseen-charger-shape",
            "unseen_shape",
            placement="centre",
            sockets=3,
            flap="next",
            chargers=CHARGERS,
            shapes={"round": "oval"},
        ),
    ]
    return {c.name: c for c in configs}


CONFIGS = _catalogue()


def strip_block(config: TaskConfig) -> SocketBlock:
    return SocketBlock(
        "strip", np.array(config.params["strip_xy"]), STRIP_SPACING, config.params["sockets"]
    )


def dock_block(config: TaskConfig) -> SocketBlock:
    return SocketBlock(
        "dock", np.array(config.params["dock_xy"]), DOCK_SPACING, len(config.params["chargers"])
    )


class PlugInsertionTask(ManipulationTask):
    name = "plug_insertion"
    scene_file = Path(__file__).with_name("scene.xml")
    max_ticks = 1800

    def configs(self) -> dict[str, TaskConfig]:
        return CONFIGS

    def objects(self, config: TaskConfig) -> list[str]:
        return [f"charger_{c}" for c in config.params["chargers"]]

    def customize(self, spec: mujoco.MjSpec, config: TaskConfig) -> None:
        for charger in CHARGERS:
            if charger not in config.params["chargers"]:
                spec.delete(spec.body(f"charger_{charger}"))
        # Filling runs towards +y; "next" points the flap at the next socket to be filled.
        flap = spec.geom("charger_rectangular_flap")
        flap.pos = [0.0, 0.05 if config.params["flap"] == "next" else -0.05, 0.066]
        if config.params["shapes"].get("round") == "oval":
            head = spec.geom("charger_round")
            head.type = mujoco.mjtGeom.mjGEOM_ELLIPSOID
            head.size = [0.016, 0.024, 0.018]
            head.pos = [0.0, 0.0, 0.043]
            head.rgba = [0.55, 0.4, 0.2, 1.0]
        add_socket_block(spec, strip_block(config), config.params["strip_rgba"])
        add_socket_block(spec, dock_block(config), DOCK_GREY)

    def place_objects(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        config: TaskConfig,
        rng: np.random.Generator,
    ) -> None:
        dock = dock_block(config)
        order = rng.permutation(len(config.params["chargers"]))
        for slot, index in enumerate(order):
            charger = config.params["chargers"][index]
            xy = dock.socket_xy(slot) + rng.uniform(-0.002, 0.002, size=2)
            # Seated in the dock's hole: the prong's foot rests on the hole floor.
            set_free_body(
                model,
                data,
                f"charger_{charger}",
                np.array([*xy, 0.0052]),
                yaw=rng.uniform(-0.05, 0.05),
            )

    def evaluate(self, state: State) -> tuple[Outcome, Mapping[str, Any]]:
        m, d, config = state.model, state.data, state.config
        strip = strip_block(config)
        dock = dock_block(config)
        previous = state.info.get("loose_ticks", {})
        inserted: dict[str, int] = {}
        loose_ticks: dict[str, int] = {}
        for charger in config.params["chargers"]:
            body = f"charger_{charger}"
            origin = d.xpos[m.body(body).id]
            if origin[2] < -0.05:
                return Outcome("failure", f"the {charger} charger fell off the table"), {}
            socket = next(
                (i for i in range(strip.count) if in_socket(origin, strip.socket_xy(i))), None
            )
            docked = any(in_socket(origin, dock.socket_xy(i)) for i in range(dock.count))
            if socket is not None:
                inserted[charger] = socket
            held = self.grasped(state, body)
            if socket is None and not docked and not held:
                loose_ticks[charger] = previous.get(charger, 0) + 1
        info = {"inserted": inserted, "loose_ticks": loose_ticks}
        for charger, ticks in loose_ticks.items():
            if ticks >= LOOSE_TICKS:
                return Outcome("failure", f"the {charger} charger was left outside a socket"), info
        all_in = len(inserted) == len(config.params["chargers"])
        if all_in and not any(self.grasped(state, f"charger_{c}") for c in inserted):
            order = sorted(inserted, key=inserted.__getitem__)
            return Outcome("success", "all chargers inserted: " + ", ".join(order)), info
        return Outcome(), info

    @staticmethod
    def charger_name(config: TaskConfig, charger: str) -> str:
        shape = config.params["shapes"].get(charger, charger)
        return f"{shape} charger"

    def scene_entities(self, state: State) -> list[Entity]:
        config = state.config
        strip = strip_block(config)
        entities = [
            Entity(self.charger_name(config, c), "object", body=f"charger_{c}")
            for c in config.params["chargers"]
        ]
        entities += [
            Entity(f"strip socket {i}", "fixture", point=(*strip.socket_xy(i), TOP_Z))
            for i in range(strip.count)
        ]
        entities.append(Entity("dock", "fixture", point=(*dock_block(config).centre, TOP_Z)))
        return entities

    def scene_relations(self, state: State) -> list[Relation]:
        m, d, config = state.model, state.data, state.config
        strip, dock = strip_block(config), dock_block(config)
        inserted = dict(state.info.get("inserted", {}))
        relations = []
        for charger in config.params["chargers"]:
            name = self.charger_name(config, charger)
            origin = d.xpos[m.body(f"charger_{charger}").id]
            if charger in inserted:
                relations.append(Relation(name, "inside", f"strip socket {inserted[charger]}"))
            elif any(in_socket(origin, dock.socket_xy(i)) for i in range(dock.count)):
                relations.append(Relation(name, "inside", "dock"))
            elif origin[2] < 0.02:
                relations.append(Relation(name, "on", "table"))
        free = [i for i in range(strip.count) if i not in inserted.values()]
        for charger in config.params["chargers"]:
            for i in free:
                if self._covers(state, charger, strip.socket_xy(i)):
                    relations.append(
                        Relation(
                            self.charger_name(config, charger), "blocking", f"strip socket {i}"
                        )
                    )
        return relations

    @staticmethod
    def _covers(state: State, charger: str, socket_xy: np.ndarray) -> bool:
        """Some part of the charger hangs over the socket, low enough to stop a plug."""
        m, d = state.model, state.data
        for g in np.flatnonzero(m.geom_bodyid == m.body(f"charger_{charger}").id):
            centre, half = d.geom_xpos[g], m.geom_size[g]
            extent = np.abs(d.geom_xmat[g].reshape(3, 3)) @ half[:3]
            over = np.all(np.abs(centre[:2] - socket_xy) < extent[:2] + HOLE_HALF)
            if over and centre[2] > TOP_Z and centre[2] - extent[2] < TOP_Z + 0.08:
                return True
        return False
