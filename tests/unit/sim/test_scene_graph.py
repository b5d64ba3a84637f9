"""Scene graphs: boxes from the segmentation render agree with the projected 3D state, the
relations follow the physics (inside, blocking, grasped), and the text form is stable."""

import asyncio

import numpy as np
import pytest

from sim.core.rendering import RenderingUnavailable, process_renderer
from sim.core.scene_graph import SceneGraph, build_scene_graph
from sim.core.scene_graph.projection import project
from sim.core.scripted.plug_insertion import scripted_actions
from sim.core.tasks import load_task


def _segmentation(state):  # type: ignore[no-untyped-def]
    try:
        return asyncio.run(process_renderer().segmentation(state, "scene", 320, 240))
    except RenderingUnavailable as exc:
        pytest.fail(f"offscreen rendering must work on the platform's machines: {exc}")


def test_projection_puts_the_workspace_inside_the_image() -> None:
    task = load_task("plug_insertion")
    state = task.reset(0)
    uv = project(state.model, state.data, "scene", 320, 240, np.array([[0.55, 0.0, 0.02]]))[0]
    assert 0 < uv[0] < 320 and 0 < uv[1] < 240


def test_segmentation_boxes_contain_the_projected_centres() -> None:
    task = load_task("plug_insertion")
    state = task.reset(0)
    seg = build_scene_graph(task, state, segmentation=_segmentation(state))
    proj = build_scene_graph(task, state)
    assert seg.box_source == "segmentation" and proj.box_source == "projection"
    for node in seg.nodes:
        if node.kind == "object" and node.box:
            other = next(n for n in proj.nodes if n.name == node.name)
            x0, y0, x1, y1 = other.box  # type: ignore[misc]
            assert x0 - 3 <= node.center[0] <= x1 + 3 and y0 - 3 <= node.center[1] <= y1 + 3


def test_relations_follow_the_physics() -> None:
    task = load_task("plug_insertion")
    _, final = scripted_actions("strip3-flap-next-centre", 0, ("rectangular", "small", "round"))
    facts = {(r.subject, r.predicate, r.object) for r in build_scene_graph(task, final).relations}
    assert ("rectangular charger", "inside", "strip socket 0") in facts
    assert ("rectangular charger", "blocking", "strip socket 1") in facts
    assert ("round charger", "inside", "dock") in facts


def test_text_form_is_stable_and_json_round_trips() -> None:
    task = load_task("tabletop")
    state = task.reset(2, task.config("red-in-yellow"))
    graph = build_scene_graph(task, state)
    assert graph.to_text() == build_scene_graph(task, state).to_text()
    assert SceneGraph.from_json(graph.to_json()).to_json() == graph.to_json()
    lines = graph.to_text().splitlines()
    assert lines[0].startswith("gripper open at (")
    assert "red block on table" in lines
