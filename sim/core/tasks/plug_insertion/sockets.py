"""Socket blocks built from boxes: a slab with rectangular holes (the power strip, and the
dock the chargers start in). Building them in code lets a config choose 2 or 3 sockets and
where the block stands; the holes are real geometry, so a prong only goes in where there is
room."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

HOLE_HALF = np.array([0.008, 0.012])  # x, y half-sizes of a socket hole
TOP_Z = 0.03  # top surface of a socket block
FLOOR_Z = 0.005  # bottom of the holes
HALF_WIDTH = 0.04  # half-size of the block across the strip (x)


@dataclass(frozen=True)
class SocketBlock:
    name: str
    centre: np.ndarray  # xy of the block's centre on the table
    spacing: float
    count: int

    def socket_xy(self, index: int) -> np.ndarray:
        """Socket 0 is the rightmost from the robot's view (lowest y)."""
        offset = (index - (self.count - 1) / 2) * self.spacing
        return self.centre + np.array([0.0, offset])

    @property
    def half_length(self) -> float:
        return (self.count - 1) * self.spacing / 2 + 0.05


def add_socket_block(spec: mujoco.MjSpec, block: SocketBlock, rgba: list[float]) -> None:
    body = spec.worldbody.add_body(name=block.name, pos=[*block.centre, 0.0])
    half_len = block.half_length
    dark = [c * 0.6 for c in rgba[:3]] + [1.0]

    def box(name: str, centre: list[float], half: list[float], colour: list[float]) -> None:
        body.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=centre,
            size=half,
            rgba=colour,
            friction=[0.6, 0.01, 0.001],
        )

    box(f"{block.name}_base", [0, 0, FLOOR_Z / 2], [HALF_WIDTH, half_len, FLOOR_Z / 2], dark)
    layer = (TOP_Z - FLOOR_Z) / 2
    zc = FLOOR_Z + layer
    rail = (HALF_WIDTH - HOLE_HALF[0]) / 2
    for side, sign in (("front", -1), ("back", 1)):
        box(
            f"{block.name}_rail_{side}",
            [sign * (HOLE_HALF[0] + rail), 0, zc],
            [rail, half_len, layer],
            rgba,
        )
    # Between and beyond the holes along the strip.
    edges = [-half_len]
    for i in range(block.count):
        y = block.socket_xy(i)[1] - block.centre[1]
        edges += [y - HOLE_HALF[1], y + HOLE_HALF[1]]
    edges.append(half_len)
    for k in range(0, len(edges), 2):
        lo, hi = edges[k], edges[k + 1]
        box(
            f"{block.name}_bridge_{k // 2}",
            [0, (lo + hi) / 2, zc],
            [HOLE_HALF[0], (hi - lo) / 2, layer],
            rgba,
        )
    for i in range(block.count):
        y = block.socket_xy(i)[1] - block.centre[1]
        body.add_site(
            name=f"{block.name}_socket_{i}",
            pos=[0, y, FLOOR_Z],
            size=[0.004, 0.004, 0.004],
            rgba=[0, 0, 0, 0],
        )


def in_socket(prong_origin: np.ndarray, socket_xy: np.ndarray, slack: float = 0.004) -> bool:
    """The prong's foot is down in the hole: below the top by most of its length, inside."""
    inside = np.all(np.abs(prong_origin[:2] - socket_xy) <= HOLE_HALF - 0.005 + slack)
    return bool(inside and prong_origin[2] < TOP_Z - 0.012)
