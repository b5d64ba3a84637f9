"""2D scene graphs of the third-person image (section 3.3.3, App. B.0.2)."""

from sim.core.scene_graph.builder import build_scene_graph
from sim.core.scene_graph.graph import Entity, Node, Relation, SceneGraph

__all__ = ["Entity", "Node", "Relation", "SceneGraph", "build_scene_graph"]
