"""Where each verb leaves its first argument, learned from training transitions, and the
world model's children checked and repaired against it."""

from __future__ import annotations

from services.planner.engine.data.dataset import grammar_examples, transitions_from_rows
from services.planner.engine.grammar.position_effects import (
    ANY,
    MAX_SPREAD_PX,
    PositionEffects,
    centres,
)
from services.planner.engine.grammar.subgoal_grammar import SubgoalGrammar
from tests.unit.planner import synthetic
from tests.unit.planner.synthetic import START, holding, placed


def _block(u: int, v: int) -> str:
    return f"red block at ({u}, {v}) box [{u - 5} {v - 5} {u + 5} {v + 5}]"


def _grasp(at: tuple[int, int], lift: tuple[int, int]) -> tuple[str, tuple[str, ...], str, str]:
    u, v = at[0] + lift[0], at[1] + lift[1]
    before = f"gripper open at (0, 0)\n{_block(*at)}"
    after = f"gripper closed at ({u}, {v})\n{_block(u, v)}"
    return ("grasp", ("red block",), before, after)


LIFTS = [(-5, -38), (-4, -39), (-6, -37), (-5, -38), (-3, -38)] * 3


def test_a_grasp_s_lift_is_learned_from_the_object_s_own_place_wherever_it_is() -> None:
    effects = PositionEffects.learn(
        [_grasp((40 + 10 * i, 80 + 3 * i), lift) for i, lift in enumerate(LIFTS)]
    )
    assert effects.anchors == {"grasp": 0}
    move = effects.moves["grasp"][ANY]
    assert move.offset == (-5, -38) and move.tolerance == 2 and move.examples == len(LIFTS)
    # a place no training scene had (a moved dock): the same lift from there
    parent = _grasp((250, 200), (0, 0))[2]
    assert effects.expected("grasp", ("red block",), parent)[0] == (245, 162)  # type: ignore[index]


def test_a_child_written_beyond_the_tolerance_is_named_and_moved_with_its_box() -> None:
    effects = PositionEffects.learn([_grasp((60, 90), lift) for lift in LIFTS])
    parent = _grasp((60, 90), (0, 0))[2]
    near = _grasp((60, 90), (-6, -37))[3]  # within 2 px of (55, 52)
    assert effects.errors("grasp", ("red block",), parent, near) == []
    assert effects.apply("grasp", ("red block",), parent, near) == near
    far = _grasp((60, 90), (-30, -30))[3]  # the world model lifted it above something else
    [error] = effects.errors("grasp", ("red block",), parent, far)
    assert error == "moved 'red block' to (30, 60), learned (55, 52) within 2 px"
    fixed = effects.apply("grasp", ("red block",), parent, far)
    assert "red block at (55, 52) box [50 47 60 57]" in fixed.splitlines()
    assert "gripper closed at (30, 60)" in fixed.splitlines()  # only the edge's object moves
    # a line broken after its centre is rewritten at the learned place, the parent's box size
    broken = near.replace("(54, 53) box [49 48 59 58]", "(54, 53) box [49 48) box [ left of")
    assert broken != near
    assert effects.errors("grasp", ("red block",), parent, broken) == ["broken line of 'red block'"]
    assert "red block at (55, 52) box [50 47 60 57]" in (
        effects.apply("grasp", ("red block",), parent, broken).splitlines()
    )


def test_the_anchor_is_the_argument_whose_offsets_spread_least_and_wide_motions_are_not_used() -> (
    None
):
    uses = []
    for i in range(12):
        bowl, block = (100 + 7 * i, 50), (20 + 13 * i, 90 - 2 * i)
        before = f"bowl at {bowl}\nred block at {block}"
        after = f"bowl at {bowl}\nred block at ({bowl[0]}, {bowl[1] - 4})"
        uses.append(("place", ("red block", "bowl"), before, after))
    effects = PositionEffects.learn(uses)
    assert effects.anchors["place"] == 1 and effects.moves["place"][ANY].offset == (0, -4)
    # the most specific group present decides, here every argument's names
    assert "red block, bowl" in effects.moves["place"]
    wide = PositionEffects.learn(
        [_grasp((60, 90), (0, -38 + (-1) ** i * (MAX_SPREAD_PX + 4))) for i in range(12)]
    )
    assert not wide.moves["grasp"][ANY].usable
    assert wide.expected("grasp", ("red block",), _grasp((60, 90), (0, 0))[2]) is None


def test_the_grammar_learns_positions_round_trips_them_and_repairs_with_them() -> None:
    grammar = SubgoalGrammar.from_examples(
        grammar_examples(transitions_from_rows(synthetic.rows(20)))
    )
    # every synthetic place ends at one point: both anchors fit it exactly, the first wins
    assert grammar.positions.anchors["place"] == 0
    assert grammar.positions.moves["place"][ANY].offset == (40, 18)
    assert SubgoalGrammar.from_json(grammar.to_json()).positions == grammar.positions
    # a grammar saved before positions were learned checks none
    saved = grammar.to_json()
    del saved["positions"]
    assert SubgoalGrammar.from_json(saved).positions == PositionEffects()
    written = placed("red").replace("red block at (60, 30)", "red block at (20, 30)")
    errors = grammar.effect_errors("place(red block, bowl)", holding("red"), written)
    assert errors == ["moved 'red block' to (20, 30), learned (60, 30) within 0 px"]
    fixed = grammar.with_effects("place(red block, bowl)", holding("red"), written)
    assert centres(fixed)["red block"] == (60, 30)
    assert grammar.effect_errors("grasp(red block)", START, holding("red")) == []
