"""The one reader of the edge and scene-graph text forms (shared/scene_text.py)."""

from shared.scene_text import (
    DONE_EDGE,
    boxed_node_centers,
    canonical_edge,
    node_centers,
    node_states,
    normalized_relation_lines,
    parse_edge,
    read_subgoal,
    relation_lines,
    scene_entities,
)

SCENE = """gripper open at (160, 40)
small charger at (130, 62) box [121 55 139 70]
strip socket 0 at (200, 150)
small charger inside dock
gripper  Grasped box"""


def test_edges_are_read_strictly_for_the_grammar_and_leniently_for_system_1() -> None:
    assert parse_edge("insert(small charger, strip socket 0)") == (
        "insert",
        ("small charger", "strip socket 0"),
    )
    assert parse_edge("insert(small charger,)") is None
    assert parse_edge(DONE_EDGE) is None
    assert canonical_edge("insert( small charger ,strip socket 0)") == (
        "insert(small charger, strip socket 0)"
    )
    assert read_subgoal("Insert(Small Charger,, strip socket 0)").args == (
        "small charger",
        "strip socket 0",
    )
    assert read_subgoal(" <done> ").verb == "<done>"


def test_scene_lines_are_nodes_then_relations() -> None:
    assert scene_entities(SCENE) == {"gripper", "small charger", "strip socket 0"}
    assert node_states(SCENE) == {"gripper": "open"}
    assert relation_lines(SCENE) == {"small charger inside dock", "gripper  Grasped box"}
    assert normalized_relation_lines(SCENE) == {
        "small charger inside dock",
        "gripper grasped box",
    }
    centers = node_centers(SCENE)
    assert centers["gripper open"] == centers["gripper"] == (160, 40)
    assert boxed_node_centers(SCENE) == {"small charger": (130, 62)}
