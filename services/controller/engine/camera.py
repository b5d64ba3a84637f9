"""The scene camera's calibration, for matching a subgoal's argument to an observed object.

System 1 reads a subgoal as text: `grasp(round charger)`, and the scene graph says where the
round charger is in the image (its pixel centre). The robot state lists object poses by
slot, not by those names. Projecting each object's position into the scene camera (its
pose and field of view are part of the task's model, as a real cell's camera calibration
would be) and taking the one nearest to the argument's pixel centre says which slot the
edge is about, so the policy can be given that object's offset from the gripper directly.
Only nodes with a box (things that are seen, not points such as a socket) are paired.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cache

import numpy as np

from services.controller.engine.features import RobotState
from sim.core.scene_graph.projection import project

CAMERA, WIDTH, HEIGHT = "scene", 320, 240  # the scene graphs' camera and image size
MAX_MATCH_PIXELS = 40.0  # a box centre this far from an object's projection is not it


class SceneCamera:
    def __init__(self, task_name: str) -> None:
        import mujoco  # here, not at the top: `sim` (imported above) must pick the GL backend

        from sim.core.tasks import load_task

        task = load_task(task_name)
        self.model = task.model(task.default_config())
        self.data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, self.data)  # cameras are placed by mj_camlight; fixed

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 2) pixels of the scene graphs' image."""
        return project(self.model, self.data, CAMERA, WIDTH, HEIGHT, np.asarray(points))

    def backproject(self, center: tuple[float, float], z: float = 0.0) -> np.ndarray:
        """The world point at height `z` that pixel `center` sees (the inverse of
        `project` on that plane). A fixture given only by its pixel centre (a socket, the
        spot an object should end up at) becomes a metric point near the table; for a point
        above the plane the result is displaced along the ray by a fixed, smooth amount,
        which a policy absorbs."""
        cam = self.model.camera(CAMERA).id
        pos = self.data.cam_xpos[cam]
        rot = self.data.cam_xmat[cam].reshape(3, 3)
        focal = 0.5 * HEIGHT / np.tan(np.deg2rad(self.model.cam_fovy[cam]) / 2)
        ray = rot @ np.array(
            [(center[0] - WIDTH / 2) / focal, -(center[1] - HEIGHT / 2) / focal, -1.0]
        )
        t = (z - pos[2]) / ray[2] if abs(ray[2]) > 1e-9 else 0.0
        return np.asarray(pos + t * ray, dtype=np.float32)

    def assign(
        self, centers: dict[str, tuple[int, int]], positions: Sequence[np.ndarray]
    ) -> dict[str, int]:
        """Name -> slot: the one-to-one pairing of named image boxes and observed objects
        with the least total pixel distance (a handful of each, so by enumeration). A pair
        farther apart than MAX_MATCH_PIXELS is no match. Pairing them all, rather than
        taking the object nearest one name, keeps a fixture with a box (a drawer, whose body
        origin projects far from its box centre) from taking the object that sits in it."""
        names = list(centers)
        if not names or not len(positions):
            return {}
        pixels = self.project(np.stack([np.asarray(p)[:3] for p in positions]))
        uv = np.asarray([centers[n] for n in names], dtype=np.float64)
        distance = np.linalg.norm(uv[:, None, :] - pixels[None, :, :], axis=2)  # (names, slots)
        best = dict(_least_cost_pairing(distance))
        return {names[n]: k for n, k in best.items() if distance[n, k] <= MAX_MATCH_PIXELS}


def _least_cost_pairing(distance: np.ndarray) -> list[tuple[int, int]]:
    """(row, column) pairs, one per row or column (whichever are fewer), distinct on both
    sides, with the least total distance."""
    rows, cols = distance.shape
    if rows > cols:
        return [(r, c) for c, r in _least_cost_pairing(distance.T)]
    chosen = min(
        itertools.permutations(range(cols), rows),
        key=lambda cs: sum(distance[r, c] for r, c in enumerate(cs)),
    )
    return list(enumerate(chosen))


@cache
def scene_camera(task_name: str) -> SceneCamera:
    return SceneCamera(task_name)


@dataclass(frozen=True)
class EdgeGeometry:
    """Where an edge acts, in the world: the observed object it names (its slot), the
    point its second argument is at (a socket, the drawer), and the point its object should
    end up at (its first argument in the next node). Points come from pixel centres
    through `backproject`; None where the texts do not say."""

    argument_object: int | None = None
    second_point: np.ndarray | None = None
    goal_point: np.ndarray | None = None
    scene_points: tuple[np.ndarray | None, ...] = ()  # the flat policy's (scene_geometry)

    def on(self, state: RobotState, edge_ticks: int | None = None) -> RobotState:
        """`state` with this geometry (and, if given, the ticks since the edge began)."""
        return replace(
            state,
            edge_ticks=state.edge_ticks if edge_ticks is None else edge_ticks,
            argument_object=self.argument_object,
            second_point=self.second_point,
            goal_point=self.goal_point,
            scene_points=self.scene_points,
        )


def edge_geometry(
    task_name: str,
    edge: str,
    node: str,
    next_node: str,
    objects: Sequence[np.ndarray],
    goal_shift: np.ndarray | None = None,
    goal_plane: float = 0.0,
) -> EdgeGeometry:
    """The edge's geometry, matched in the scene graph `node` the edge starts from (call it
    once, where the edge starts: the object then moves, and its start position is what the
    node text says). The goal point is back-projected onto the plane at height `goal_plane`
    (m, FeatureSpec.goal_planes), then `goal_shift` (m) is added (FeatureSpec.goal_shifts)."""
    from shared.scene_text import boxed_node_centers, node_centers, read_subgoal

    args = read_subgoal(edge).args
    if not args:
        return EdgeGeometry()
    camera = scene_camera(task_name)
    now, after = node_centers(node), node_centers(next_node)
    second = now.get(args[1]) if len(args) > 1 else None
    goal = after.get(args[0])
    goal_point = None if goal is None else camera.backproject(pixel_middle(goal), goal_plane)
    if goal_point is not None and goal_shift is not None:
        goal_point = (goal_point + goal_shift).astype(np.float32)
    return EdgeGeometry(
        argument_object=camera.assign(boxed_node_centers(node), objects).get(args[0]),
        second_point=None if second is None else camera.backproject(pixel_middle(second)),
        goal_point=goal_point,
    )


def pixel_middle(center: tuple[int, int]) -> tuple[float, float]:
    """The continuous image point a scene graph's integer centre stands for. The texts
    truncate a projected point to the pixel it falls in, so the point lies anywhere in that
    pixel and its middle is the unbiased guess. Taken as the pixel's corner instead, every
    socket point is off by half a pixel on average and up to a whole one (3 x 5.5 mm here),
    more than an insertion's 3 mm of slack."""
    return center[0] + 0.5, center[1] + 0.5


def fixture_names(node: str, objects: Sequence[np.ndarray], task_name: str) -> list[str]:
    """The entities of scene graph `node` that are not observed objects (sockets, a dock, a
    drawer), sorted by name so a slot means the same fixture in every scene of a task: all
    named places but the gripper and the boxes `SceneCamera.assign` pairs with an object."""
    from shared.scene_text import boxed_node_centers, node_centers

    objects_seen = scene_camera(task_name).assign(boxed_node_centers(node), objects)
    return sorted(
        name
        for name in node_centers(node)
        if not name.startswith("gripper") and name not in objects_seen
    )


def scene_geometry(
    task_name: str, node: str, objects: Sequence[np.ndarray], points: int
) -> EdgeGeometry:
    """The flat policy's view of the scene it starts in: the first `points` fixtures of
    `node` (`fixture_names`) as world points on the table plane, None for slots beyond
    them. Fixtures do not move, so the start scene places them for the whole episode."""
    from shared.scene_text import node_centers

    centers = node_centers(node)
    camera = scene_camera(task_name)
    names = fixture_names(node, objects, task_name)[:points]
    located = [camera.backproject(pixel_middle(centers[name])) for name in names]
    return EdgeGeometry(scene_points=(*located, *([None] * (points - len(located)))))
