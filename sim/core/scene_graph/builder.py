"""Build the scene graph of a state: boxes from the segmentation render (every pixel labelled
with the geom that drew it), the gripper projected from its measured pose, relations from the
task (inside, on, blocking) and from the image (left_of, right_of) and contacts (grasped)."""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from sim.core.scene_graph.graph import Node, Relation, SceneGraph
from sim.core.scene_graph.projection import project

if TYPE_CHECKING:  # tasks import the graph types; the builder only needs them for hints
    from sim.core.tasks.base import ManipulationTask, State


def _geoms_of(model: mujoco.MjModel, body: str) -> np.ndarray:
    b = model.body(body).id
    return np.flatnonzero(model.geom_bodyid == b)


def _box_from_mask(mask: np.ndarray) -> tuple[int, int, int, int] | None:
    ys, xs = np.nonzero(mask)
    if xs.size == 0:
        return None
    return int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max())


def _projected_box(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    geoms: np.ndarray,
    camera: str,
    width: int,
    height: int,
) -> tuple[int, int, int, int]:
    corners = []
    for g in geoms:
        half = model.geom_rbound[g]
        c = data.geom_xpos[g]
        corners += [
            c + np.array([dx, dy, dz]) * half for dx in (-1, 1) for dy in (-1, 1) for dz in (-1, 1)
        ]
    uv = project(model, data, camera, width, height, np.array(corners))
    x0, y0 = np.clip(uv.min(axis=0), 0, [width - 1, height - 1])
    x1, y1 = np.clip(uv.max(axis=0), 0, [width - 1, height - 1])
    return int(x0), int(y0), int(x1), int(y1)


def build_scene_graph(
    task: ManipulationTask,
    state: State,
    *,
    camera: str = "scene",
    width: int = 320,
    height: int = 240,
    segmentation: np.ndarray | None = None,
) -> SceneGraph:
    model, data = state.model, state.data
    seg_ids = None
    if segmentation is not None:
        geom_type = int(mujoco.mjtObj.mjOBJ_GEOM)
        seg_ids = np.where(segmentation[..., 1] == geom_type, segmentation[..., 0], -1)
    binding = task.binding(model)
    eef = data.site_xpos[binding.eef_site]
    gripper_uv = project(model, data, camera, width, height, eef)[0]
    closed = binding.gripper_opening(data) < 0.075 and state.gripper > 0.5
    nodes = [
        Node(
            "gripper",
            "gripper",
            (int(gripper_uv[0]), int(gripper_uv[1])),
            state="closed" if closed else "open",
        )
    ]
    relations: list[Relation] = []
    objects: list[tuple[float, str]] = []
    for entity in task.scene_entities(state):
        if entity.body is not None:
            position = data.xpos[model.body(entity.body).id]
            geoms = _geoms_of(model, entity.body)
            if seg_ids is not None:
                box = _box_from_mask(np.isin(seg_ids, geoms))
            else:
                box = _projected_box(model, data, geoms, camera, width, height)
            if task.grasped(state, entity.body):
                relations.append(Relation("gripper", "grasped", entity.name))
        else:
            position, box = np.asarray(entity.point), None
        uv = project(model, data, camera, width, height, position)[0]
        center = (int(uv[0]), int(uv[1]))
        if box is not None:
            center = ((box[0] + box[2]) // 2, (box[1] + box[3]) // 2)
        visible = box is not None or entity.body is None
        nodes.append(Node(entity.name, entity.kind, center, box, visible))
        if entity.kind == "object":
            objects.append((center[0], entity.name))
    objects.sort()
    relations += [Relation(a, "left_of", b) for (_, a), (_, b) in itertools.pairwise(objects)]
    relations += task.scene_relations(state)
    return SceneGraph(
        camera=camera,
        width=width,
        height=height,
        nodes=tuple(nodes),
        relations=tuple(sorted(set(relations))),
        box_source="segmentation" if segmentation is not None else "projection",
    )
