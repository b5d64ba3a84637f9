"""The world model's scene deltas give back the next node exactly, and any decoded text
gives a well-formed node."""

from __future__ import annotations

from services.planner.engine.text.scene_delta import apply_delta, canonical, scene_delta

PARENT = """gripper open at (130, 10)
dock at (132, 103)
small charger at (107, 112) box [101 105 113 119]
strip socket 0 at (186, 113)
small charger inside dock"""

CHILD = """gripper closed at (107, 60)
dock at (132, 103)
small charger at (107, 70) box [101 63 113 77]
strip socket 0 at (186, 113)
gripper grasped small charger"""


def test_a_delta_names_only_the_changed_lines_and_restores_the_child() -> None:
    delta = scene_delta(PARENT, CHILD)
    assert "dock at (132, 103)" not in delta and "strip socket 0" not in delta
    assert "- small charger inside dock" in delta.splitlines()
    assert "+ gripper grasped small charger" in delta.splitlines()
    assert "- small charger" in delta.splitlines()  # a node line goes by its head
    assert apply_delta(PARENT, delta) == canonical(CHILD)
    assert len(delta.splitlines()) == 6  # of the child's 5 lines and the parent's 5


def test_an_unchanged_scene_has_an_empty_delta() -> None:
    assert scene_delta(PARENT, PARENT) == ""
    assert apply_delta(PARENT, "") == canonical(PARENT)


def test_malformed_or_impossible_deltas_still_give_a_node() -> None:
    out = apply_delta(PARENT, "- no such line\nrubbish\n+ \n+ small charger on table")
    lines = out.splitlines()
    assert "small charger on table" in lines and "rubbish" not in out
    assert lines[0].startswith("gripper")  # canonical order: the gripper, nodes, relations
    assert lines[-1] == "small charger on table"


def test_a_child_keeps_the_parent_s_nodes_one_line_each() -> None:
    """A second gripper written without removing the first, a node the parent lacks, a
    node removed and not written again: the child has the parent's nodes, each once."""
    delta = "\n".join(
        [
            "+ gripper closed at (107, 60)",  # `- gripper open` forgotten
            "+ bowl at (1, 2)",  # no bowl in the parent
            "- dock",  # removed, never written again
            "+ gripper grasped small charger",
        ]
    )
    lines = apply_delta(PARENT, delta).splitlines()
    assert [ln for ln in lines if ln.startswith("gripper ") and " at (" in ln] == [
        "gripper closed at (107, 60)"
    ]
    assert "dock at (132, 103)" in lines and not [ln for ln in lines if "bowl" in ln]
    assert "gripper grasped small charger" in lines


def test_canonical_is_idempotent_and_drops_blank_lines() -> None:
    text = canonical(PARENT + "\n\n")
    assert canonical(text) == text and "" not in text.splitlines()
