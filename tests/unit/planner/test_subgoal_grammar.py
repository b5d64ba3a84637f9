"""Syntactic and scene-graph consistency of edges (section 3.4.3)."""

from __future__ import annotations

from dataclasses import replace

from services.planner.engine.data.dataset import (
    grammar_examples,
    shortest_success,
    transitions_from_rows,
)
from services.planner.engine.grammar.subgoal_grammar import SubgoalGrammar
from shared.scene_text import DONE_EDGE, canonical_edge, parse_edge, scene_entities
from tests.unit.planner import synthetic

SIM_SCENE = (
    "gripper open at (130, 10)\n"
    "box at (138, 105) box [107 71 170 139]\n"
    "drawer at (151, 119) box [72 43 230 196]\n"
    "spam can at (69, 131) box [38 99 100 163] (occluded)\n"
    "box inside drawer\n"
    "spam can on table"
)


def _grammar() -> SubgoalGrammar:
    return SubgoalGrammar.from_examples(grammar_examples(transitions_from_rows(synthetic.rows(4))))


def test_scene_entities_are_the_node_names_of_the_text_form() -> None:
    assert scene_entities(SIM_SCENE) == {"gripper", "box", "drawer", "spam can"}


def test_edges_parse_as_verb_and_arguments() -> None:
    assert parse_edge("insert(small charger, strip socket 0)") == (
        "insert",
        ("small charger", "strip socket 0"),
    )
    assert parse_edge("close(drawer)") == ("close", ("drawer",))
    assert parse_edge("grasp(red block") is None
    assert parse_edge("grasp(a, )") is None


def test_canonical_edges_drop_stray_spaces_and_keep_other_text() -> None:
    written = "insert(small charger, strip socket 1)"
    assert canonical_edge("insert( small charger,strip socket 1 )") == written
    assert canonical_edge(written) == written
    assert canonical_edge(" <done> ") == DONE_EDGE
    assert canonical_edge("grasp(red block") == "grasp(red block"


def test_forms_and_constants_are_learned_from_the_training_edges() -> None:
    grammar = _grammar()
    assert grammar.forms == {"grasp": 1, "place": 2}
    assert grammar.constants["place"] == [[], []]  # the bowl is a node of the scene
    table = SubgoalGrammar.from_examples([("place(box, table)", SIM_SCENE)])
    assert table.constants["place"] == [[], ["table"]]
    assert table.check("place(spam can, table)", SIM_SCENE) is None


def test_inconsistent_edges_are_refused_with_a_reason() -> None:
    grammar = _grammar()
    start = synthetic.START
    assert grammar.check("grasp(red block)", start) is None
    assert grammar.check(DONE_EDGE, start) is None
    assert (grammar.check("fly(red block)", start) or "").startswith("syntax: unknown")
    assert (grammar.check("grasp(red block, bowl)", start) or "").startswith("syntax: grasp takes")
    assert (grammar.check("grasp(purple block)", start) or "").startswith("scene:")
    assert (grammar.check("grasp red block", start) or "").startswith("syntax:")


def test_done_needs_the_shortest_successful_episode_s_edges() -> None:
    transitions = transitions_from_rows(synthetic.rows(4))
    assert shortest_success(transitions) == 2  # grasp and place the red block
    grammar = SubgoalGrammar.from_examples(
        grammar_examples(transitions), shortest_success(transitions)
    )
    assert "plan: <done> after 1 edges" in str(grammar.check(DONE_EDGE, synthetic.START, 1))
    assert grammar.check(DONE_EDGE, synthetic.START, 2) is None
    assert grammar.check(DONE_EDGE, synthetic.START) is None  # where the plan's length is unknown
    again = SubgoalGrammar.from_json(grammar.to_json())
    assert again.shortest_plan == 2
    assert SubgoalGrammar.from_json({"forms": {}, "constants": {}}).shortest_plan == 0


def test_grammar_round_trips_through_json() -> None:
    grammar = _grammar()
    assert SubgoalGrammar.from_json(grammar.to_json()) == grammar


def test_preconditions_are_learned_from_the_scenes_around_each_verb() -> None:
    examples = []
    for colour in ("red", "blue") * 6:
        start = f"gripper open at (1, 1)\n{colour} block at (2, 2)\n{colour} block on table"
        held = f"gripper closed at (2, 2)\n{colour} block at (2, 2)\ngripper grasped {colour} block"
        placed = f"gripper open at (3, 3)\n{colour} block at (3, 3)\n{colour} block inside bowl"
        examples += [
            (f"grasp({colour} block)", start, held),
            (f"place({colour} block, bowl)", held, placed),
        ]
    grammar = SubgoalGrammar.from_examples(examples)
    assert grammar.requires == {  # node states too: every grasp began with the gripper open
        "grasp": ["gripper open", "{0} on table"],
        "place": ["gripper closed", "gripper grasped {0}"],
    }
    assert {"gripper closed", "gripper grasped {0}", "gripper grasped {*}"} <= set(
        grammar.forbids["grasp"]
    )
    holding_blue = (
        "gripper closed at (2, 2)\nred block at (2, 2)\nblue block at (5, 5)\n"
        "red block on table\ngripper grasped blue block"
    )
    assert "needs 'gripper open'" in str(grammar.check("grasp(red block)", holding_blue))
    # the world model can leave the gripper open in a node where it holds a block
    open_holding = holding_blue.replace("gripper closed", "gripper open")
    assert "while 'gripper grasped something'" in str(
        grammar.check("grasp(red block)", open_holding)
    )
    scene = "gripper open at (1, 1)\nred block at (2, 2)\nblue block at (5, 5)\nred block on table"
    assert grammar.check("grasp(red block)", scene) is None
    assert "needs 'gripper closed'" in str(grammar.check("place(red block, bowl)", scene))
    closed_on_nothing = scene.replace("gripper open", "gripper closed")
    assert "needs 'gripper grasped red block'" in str(
        grammar.check("place(red block, bowl)", closed_on_nothing)
    )
    assert "needs 'blue block on table'" in str(grammar.check("grasp(blue block)", scene))
    assert SubgoalGrammar.from_json(grammar.to_json()) == grammar


def test_a_forbidden_template_can_stand_for_any_other_entity() -> None:
    """Sockets filled one by one, never one that holds a charger already: the grammar
    learns `{*} inside {1}` and refuses a second charger for a full socket."""
    examples = []
    for first, second in (("small", "round"), ("round", "small")) * 6:
        held = (
            f"gripper closed at (1, 1)\n{first} charger at (1, 1)\ngripper grasped {first} charger"
        )
        done = f"gripper open at (2, 2)\n{first} charger at (2, 2)\n{first} charger inside socket 0"
        examples.append((f"insert({first} charger, socket 0)", held, done))
        held2 = done.replace("gripper open at (2, 2)", "gripper closed at (3, 3)")
        held2 += f"\n{second} charger at (3, 3)\ngripper grasped {second} charger"
        done2 = held2.replace(
            f"gripper grasped {second} charger", f"{second} charger inside socket 1"
        )
        examples.append((f"insert({second} charger, socket 1)", held2, done2))
    grammar = SubgoalGrammar.from_examples(examples)
    assert "{*} inside {1}" in grammar.forbids["insert"]
    full = (
        "gripper closed at (3, 3)\nsmall charger at (2, 2)\nround charger at (3, 3)\n"
        "small charger inside socket 0\ngripper grasped round charger"
    )
    assert "while 'something inside socket 0'" in str(
        grammar.check("insert(round charger, socket 0)", full)
    )
    assert grammar.check("insert(round charger, socket 1)", full) is None


def _strip(filled: dict[int, str], holding: str) -> str:
    lines = ["gripper closed at (1, 1)", f"{holding} charger at (1, 1)"]
    lines += [f"strip socket {i} at ({10 + i}, 5)" for i in range(3)]
    lines += [f"{name} charger at ({10 + i}, 5)" for i, name in filled.items()]
    lines += [f"{name} charger inside strip socket {i}" for i, name in filled.items()]
    return "\n".join([*lines, f"gripper grasped {holding} charger"])


def _socket_examples(order: tuple[int, ...]) -> list[tuple[str, str, str]]:
    """Chargers inserted one per socket in `order`, six episodes."""
    examples = []
    for _ in range(6):
        filled: dict[int, str] = {}
        for socket, name in zip(order, ("small", "round", "flat"), strict=False):
            before = _strip(filled, name)
            filled[socket] = name
            after = _strip(filled, "spare").replace("gripper grasped spare charger", "")
            examples.append((f"insert({name} charger, strip socket {socket})", before, after))
    return examples


def test_a_numbered_argument_filled_lowest_first_in_training_is_refused_out_of_order() -> None:
    grammar = SubgoalGrammar.from_examples(_socket_examples((0, 1, 2)))
    assert grammar.ordered == {"insert": [1]}
    empty = _strip({}, "round")
    assert "takes 'strip socket 0' before 'strip socket 1'" in str(
        grammar.check("insert(round charger, strip socket 1)", empty)
    )
    assert grammar.check("insert(round charger, strip socket 0)", empty) is None
    one_in = _strip({0: "small"}, "round")  # socket 0 taken: socket 1 is the lowest allowed
    assert grammar.check("insert(round charger, strip socket 1)", one_in) is None
    assert SubgoalGrammar.from_json(grammar.to_json()) == grammar
    old = {k: v for k, v in grammar.to_json().items() if k != "ordered"}
    assert SubgoalGrammar.from_json(old).ordered == {}  # grammars from before: no order check


def test_no_order_is_learned_where_training_filled_out_of_order() -> None:
    grammar = SubgoalGrammar.from_examples(_socket_examples((2, 0, 1)))
    assert grammar.ordered == {}
    assert grammar.check("insert(round charger, strip socket 1)", _strip({}, "round")) is None


def test_an_argument_that_always_held_one_name_must_hold_it() -> None:
    examples = [("close(drawer)", SIM_SCENE)] * 10 + [("push(box)", SIM_SCENE)] * 5
    examples += [("push(spam can)", SIM_SCENE)] * 5
    grammar = SubgoalGrammar.from_examples(examples)
    assert grammar.fixed == {"close": {0: "drawer"}}  # push took two names: left open
    assert grammar.check("close(drawer)", SIM_SCENE) is None
    assert "close takes 'drawer' at argument 0" in str(grammar.check("close(spam can)", SIM_SCENE))
    assert grammar.check("push(spam can)", SIM_SCENE) is None
    assert SubgoalGrammar.from_json(grammar.to_json()) == grammar
    old = {k: v for k, v in grammar.to_json().items() if k != "fixed"}
    assert SubgoalGrammar.from_json(old).fixed == {}  # grammars from before: nothing fixed
    few = SubgoalGrammar.from_examples([("close(drawer)", SIM_SCENE)] * 3)
    assert few.fixed == {}  # fewer than MIN_EXAMPLES uses: nothing learned


def test_done_is_refused_while_what_no_successful_episode_ended_with_holds() -> None:
    start = "gripper open at (1, 1)\nred block at (2, 2)\nbowl at (3, 3)\nred block on table"
    goal = "gripper open at (1, 1)\nred block at (3, 3)\nbowl at (3, 3)\nred block inside bowl"
    grammar = SubgoalGrammar.from_examples([], 0, [start] * 10, [goal] * 10)
    assert "red block on table" in grammar.done_forbids
    assert "{*} on table" in grammar.done_forbids  # any block, also one never seen
    assert "no successful episode ended so" in str(grammar.check(DONE_EDGE, start))
    green = start.replace("red", "green")
    assert "'{*} on table'" in str(grammar.check(DONE_EDGE, green))
    assert grammar.check(DONE_EDGE, goal) is None
    assert SubgoalGrammar.from_json(grammar.to_json()) == grammar
    old = {k: v for k, v in grammar.to_json().items() if k != "done_forbids"}
    assert SubgoalGrammar.from_json(old).done_forbids == []  # grammars from before: no check
    assert SubgoalGrammar.from_examples([], 0, [start] * 10, [goal] * 3).done_forbids == []


def test_consistent_edges_are_every_edge_the_check_lets_through() -> None:
    """The socket grammar, holding the round charger with socket 0 taken: the only
    consistent insert is into socket 1 (the lowest free one), of the charger held; and every
    edge listed passes `check`, every other form-and-argument pairing fails it."""
    grammar = SubgoalGrammar.from_examples(_socket_examples((0, 1, 2)))
    scene = _strip({0: "small"}, "round")
    edges = grammar.consistent_edges(scene)
    assert edges == ["insert(round charger, strip socket 1)", DONE_EDGE]
    names = sorted(scene_entities(scene))
    every = [f"insert({a}, {b})" for a in names for b in names if a != b]
    assert [e for e in every if grammar.check(e, scene) is None] == edges[:-1]
    # a fixed argument is only tried with its one name; a constant (not a node) is tried too
    drawer = SubgoalGrammar.from_examples(
        [("close(drawer)", SIM_SCENE)] * 10 + [("place(box, table)", SIM_SCENE)] * 10
    )
    assert drawer.consistent_edges(SIM_SCENE) == [
        "close(drawer)",
        "place(box, table)",
        DONE_EDGE,
    ]
    # <done> follows the length check
    assert DONE_EDGE not in replace(drawer, shortest_plan=2).consistent_edges(SIM_SCENE, 1)


def test_the_longest_edge_bounds_every_edge_the_check_could_let_through() -> None:
    """By a word count and by characters, no edge of a known form with the scene's names
    in its free positions is longer than `longest_edge`, which is one of them; a position
    that always held one name holds it."""
    grammar = SubgoalGrammar.from_examples(_socket_examples((0, 1, 2)))
    scene = _strip({0: "small"}, "round")
    names = sorted(scene_entities(scene))
    every = [f"insert({a}, {b})" for a in names for b in names]
    for length in (lambda e: len(e.split()), len):
        longest = grammar.longest_edge(scene, length)
        assert longest in every
        assert length(longest) == max(length(e) for e in every)
        assert length(longest) >= max(length(e) for e in grammar.consistent_edges(scene))
    drawer = SubgoalGrammar.from_examples(
        [("close(drawer)", SIM_SCENE)] * 10 + [("place(box, table)", SIM_SCENE)] * 10
    )
    assert drawer.longest_edge(SIM_SCENE, len) == "place(box, table)"  # both fixed
    assert SubgoalGrammar().longest_edge(SIM_SCENE, len) is None  # no forms learned


def test_a_node_of_every_scene_is_refused_in_a_role_training_never_gave_it() -> None:
    """The gripper and the sockets are in every socket scene and were never inserted:
    `insert(gripper, ...)` and `insert(round charger, gripper)` are refused, while the
    chargers, which come and go between scenes, stay open in both roles."""
    grammar = SubgoalGrammar.from_examples(_socket_examples((0, 1, 2)))
    assert "gripper" in grammar.never["insert"][0] and "gripper" in grammar.never["insert"][1]
    assert "strip socket 0" in grammar.never["insert"][0]
    assert "strip socket 0" not in grammar.never["insert"][1]
    scene = _strip({}, "round")
    assert "never took 'gripper' at argument 1" in str(
        grammar.check("insert(round charger, gripper)", scene)
    )
    oval = scene.replace("round", "oval")  # a charger never seen: still allowed
    assert grammar.check("insert(oval charger, strip socket 0)", oval) is None
    assert SubgoalGrammar.from_json(grammar.to_json()) == grammar
    old = {k: v for k, v in grammar.to_json().items() if k != "never"}
    assert SubgoalGrammar.from_json(old).never == {}  # grammars from before: no role check


def _insert_examples() -> list[tuple[str, str, str]]:
    """Twelve inserts: the gripper, closed on a charger, leaves it open in the socket; the
    other charger stays in its dock."""
    examples = []
    for name, other in (("small", "round"), ("round", "small")) * 6:
        rest = f"{other} charger at (5, 5)\n{other} charger inside dock"
        held = f"gripper closed at (1, 1)\n{name} charger at (1, 1)\n{rest}\n"
        held += f"gripper grasped {name} charger"
        done = f"gripper open at (2, 2)\n{name} charger at (2, 2)\n{rest}\n"
        done += f"{name} charger inside socket 0"
        examples.append((f"insert({name} charger, socket 0)", held, done))
    return examples


HELD = _insert_examples()[0][1]  # the small charger held, the round one in the dock


def test_effects_are_learned_from_what_a_verb_made_true_and_false() -> None:
    grammar = SubgoalGrammar.from_examples(_insert_examples())
    assert grammar.adds["insert"] == ["gripper open", "{0} inside {1}"]
    assert grammar.clears["insert"] == ["gripper grasped {0}"]  # a state goes by its opposite
    assert grammar.keeps == ["insert"]
    assert SubgoalGrammar.from_json(grammar.to_json()) == grammar
    # one insert in twelve that left the charger out and knocked the other one out of its
    # dock: neither is learned any more, unless that use is known to have failed
    examples: list[tuple[str, str, str] | tuple[str, str, str, bool]] = []
    examples += _insert_examples()
    edge, held, done = _insert_examples()[0]
    knocked = done.replace("small charger inside socket 0", "small charger on table")
    knocked = knocked.replace("round charger inside dock", "round charger on table")
    examples[0] = (edge, held, knocked)
    loose = SubgoalGrammar.from_examples(examples)
    assert "{0} inside {1}" not in loose.adds["insert"] and loose.keeps == []
    examples[0] = (edge, held, knocked, True)
    assert SubgoalGrammar.from_examples(examples).adds == grammar.adds


def test_a_child_that_misses_its_edge_s_effects_is_named_and_repaired() -> None:
    grammar = SubgoalGrammar.from_examples(_insert_examples())
    edge, _, right = _insert_examples()[0]
    assert grammar.effect_errors(edge, HELD, right) == []
    assert grammar.with_effects(edge, HELD, right) == right
    wrong = "gripper closed at (2, 2)\nsmall charger at (2, 2)\nround charger at (5, 5)\n"
    wrong += "gripper grasped small charger\nround charger on table"
    assert grammar.effect_errors(edge, HELD, wrong) == [
        "missing 'gripper open'",
        "missing 'small charger inside socket 0'",
        "still 'gripper grasped small charger'",
        "lost 'round charger inside dock'",
        "unreadable 'round charger on table'",  # of no relation form these examples had
    ]
    fixed = grammar.with_effects(edge, HELD, wrong)
    assert sorted(fixed.splitlines()) == sorted(right.splitlines())  # positions as written
    assert grammar.effect_errors(edge, HELD, fixed) == []
    # nothing is learned or checked for <done>, an unknown verb, or a grammar from before
    assert grammar.effect_errors(DONE_EDGE, HELD, wrong) == []
    assert grammar.effect_errors("fly(x)", HELD, wrong) == []
    assert SubgoalGrammar(forms={"insert": 2}).effect_errors(edge, HELD, wrong) == []


def test_a_position_that_always_held_a_numbered_family_must_hold_one() -> None:
    grammar = SubgoalGrammar.from_examples(_socket_examples((0, 1, 2)))
    assert grammar.family == {"insert": {1: "strip socket"}}
    scene = _strip({}, "small")
    assert "takes a strip socket N at argument 1" in str(
        grammar.check("insert(small charger, round charger)", scene + "\nround charger at (3, 3)")
    )
    assert grammar.check("insert(small charger, strip socket 0)", scene) is None
    assert SubgoalGrammar.from_json(grammar.to_json()) == grammar


def test_done_needs_what_every_successful_end_held_where_its_nodes_are_there() -> None:
    ends = [
        f"gripper open at (2, 2)\n{c} charger at (2, 2)\nsocket 0 at (2, 2)\n"
        f"{c} charger inside socket 0"
        for c in ("small", "round")
    ] * 6
    grammar = SubgoalGrammar.from_examples([], goals=ends)
    assert ("gripper open", ["gripper"]) in grammar.done_requires
    assert ("{*} inside socket 0", ["socket 0"]) in grammar.done_requires
    holding = ends[0].replace("gripper open", "gripper closed")
    assert "before 'gripper open'" in str(grammar.check(DONE_EDGE, holding))
    assert grammar.check(DONE_EDGE, ends[0]) is None
    # a scene without socket 0 is not held to `{*} inside socket 0`
    assert grammar.check(DONE_EDGE, "gripper open at (1, 1)\nsmall charger at (1, 1)") is None
    assert SubgoalGrammar.from_json(grammar.to_json()) == grammar


def test_lines_of_no_training_form_and_what_only_a_failure_leaves_are_named_and_dropped() -> None:
    examples: list[tuple[str, str, str] | tuple[str, str, str, bool]] = []
    examples += _insert_examples()
    edge, held, done = examples[0][:3]
    examples.append((edge, held, done.replace("inside socket 0", "on table"), True))  # failed
    grammar = SubgoalGrammar.from_examples(examples)
    # forms are syntax, learned from every scene; what an edge leaves, from its successes
    assert "{} on table" in grammar.relation_forms and "{} grasped {}" in grammar.relation_forms
    assert grammar.results["insert"] == ["{0} inside {1}"]  # about its arguments
    assert SubgoalGrammar.from_json(grammar.to_json()) == grammar
    written = done + "\nsmall charger\nsmall charger on table"  # as the world model wrote it
    assert grammar.effect_errors(edge, held, written) == [
        "unreadable 'small charger'",
        "unlike 'small charger on table'",
    ]
    assert grammar.with_effects(edge, held, written).splitlines() == done.splitlines()
    # a grammar from before either was learned reads every line
    saved = grammar.to_json()
    del saved["relation_forms"], saved["results"]
    assert SubgoalGrammar.from_json(saved).effect_errors(edge, held, written) == []
