"""Algorithm 1 on a scripted stand-in of the backbone, and on a tiny trained one."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import pytest

from services.planner.engine.checkpoint import load_checkpoint
from services.planner.engine.data.dataset import grammar_examples, transitions_from_rows
from services.planner.engine.grammar.subgoal_grammar import SubgoalGrammar
from services.planner.engine.search.search_model import EdgeProposal
from services.planner.engine.search.search_tree import SearchResult
from services.planner.engine.search.tree_search import SearchParams, search
from services.planner.engine.text.sequences import PlanContext
from services.planner.engine.training.training import train_planner
from shared.scene_text import DONE_EDGE
from tests.unit.planner import synthetic
from tests.unit.planner.synthetic import START, fallen, holding, placed

GRAMMAR = SubgoalGrammar.from_examples(grammar_examples(transitions_from_rows(synthetic.rows(4))))
# enough episodes for preconditions and effects (subgoal_grammar.MIN_EXAMPLES uses of a verb)
LEARNED = SubgoalGrammar.from_examples(grammar_examples(transitions_from_rows(synthetic.rows(20))))


class ScriptedModel:
    """The LM likes the blue block better; V knows that blue blocks fall over."""

    def __init__(self) -> None:
        self.proposals: dict[str, list[EdgeProposal]] = {
            START: [
                EdgeProposal("grasp(blue block)", 0.5),
                EdgeProposal("grasp(purple block)", 0.2),  # not in the scene
                EdgeProposal("grasp(red block)", 0.15),
                EdgeProposal("fly(red block)", 0.1),  # not a subgoal form
                EdgeProposal("place(red block, bowl)", 0.05),
            ],
            holding("blue"): [EdgeProposal("place(blue block, bowl)", 0.9)],
            holding("red"): [EdgeProposal("place(red block, bowl)", 0.8)],
            fallen("blue"): [EdgeProposal(DONE_EDGE, 0.7)],
            placed("red"): [EdgeProposal(DONE_EDGE, 0.6)],
        }
        self.next = {
            "grasp(blue block)": holding("blue"),
            "grasp(red block)": holding("red"),
            "place(blue block, bowl)": fallen("blue"),
            "place(red block, bowl)": placed("red"),
        }
        self.value = {
            START: 0.5,
            holding("blue"): 0.2,
            holding("red"): 0.8,
            fallen("blue"): 0.0,
            placed("red"): 1.0,
        }
        self.scores: dict[str, float] = {}  # P(e | n) of edges the beam did not propose
        self.scored: list[list[tuple[str, tuple[str, ...]]]] = []
        self.calls: list[tuple[str, int]] = []
        self.value_batches: list[int] = []

    def propose_edges(
        self, items: Sequence[tuple[PlanContext, str]], width: int
    ) -> list[list[EdgeProposal]]:
        self.calls += [(node, width) for _, node in items]
        return [self.proposals.get(node, [])[:width] for _, node in items]

    def predict_nodes(self, items: Sequence[tuple[PlanContext, str, str]]) -> list[str]:
        return [self.next.get(edge, node) for _, node, edge in items]

    def score_edges(
        self, items: Sequence[tuple[PlanContext, str, Sequence[str]]]
    ) -> list[list[float]]:
        self.scored.append([(node, tuple(edges)) for _, node, edges in items])
        return [[self.scores.get(e, 0.001) for e in edges] for _, _, edges in items]

    def values(self, items: Sequence[tuple[PlanContext, str]]) -> list[float]:
        self.value_batches.append(len(items))
        return [self.value.get(node, 0.5) for _, node in items]


def _run(variant: str, **params: object) -> tuple[ScriptedModel, SearchResult]:
    model = ScriptedModel()
    defaults: dict[str, object] = {"beam": 2, "proposals": 2, "iterations": 4}
    result = search(
        model,
        GRAMMAR,
        synthetic.INSTRUCTION,
        START,
        variant=variant,
        params=SearchParams(**{**defaults, **params}),  # type: ignore[arg-type]
    )
    return model, result


def _plan(
    model: ScriptedModel, grammar: SubgoalGrammar, variant: str, **kwargs: object
) -> SearchResult:
    """Search from START with the given model and grammar (`params`, `history` passed on)."""
    return search(model, grammar, synthetic.INSTRUCTION, START, variant=variant, **kwargs)  # type: ignore[arg-type]


def test_the_plan_alternates_nodes_and_edges_and_the_tree_serialises() -> None:
    _, result = _run("full")
    plan = result.plan
    assert plan[0] == START and len(plan) % 2 == 1
    assert plan[1::2] == result.edges
    tree = result.to_json()
    assert json.loads(json.dumps(tree))["tree"]["nodes"][0]["scene"] == START
    for node in tree["tree"]["nodes"]:
        assert {"value", "visits", "total", "q"} <= node.keys()
    for edge in tree["tree"]["edges"]:
        assert 0.0 <= edge["probability"] <= 1.0


def test_full_prefers_the_branch_with_higher_value() -> None:
    _, result = _run("full")
    assert result.edges == ["grasp(red block)", "place(red block, bowl)"]
    assert result.complete
    assert result.value == pytest.approx(1.0)


def test_tree_and_chain_follow_the_language_model_confidence() -> None:
    _, tree = _run("tree")
    assert tree.edges[0] == "grasp(blue block)"
    model, chain = _run("chain")
    assert chain.edges == ["grasp(blue block)", "place(blue block, bowl)"]
    assert all(width == 4 for _, width in model.calls)  # max(k * overgenerate, min_beam)
    assert len(chain.tree.nodes) == 4  # root + one child a step


def test_inconsistent_edges_are_filtered_and_recorded() -> None:
    _, result = _run("full", proposals=3, overgenerate=2)
    tree = result.tree
    assert not {e.text for e in tree.edges} & {"grasp(purple block)", "fly(red block)"}
    rejected = {r.text: r.reason for r in tree.rejected if r.parent == 0}
    assert rejected["grasp(purple block)"].startswith("scene:")
    assert rejected["fly(red block)"].startswith("syntax:")
    # the filter checks form and grounding only: placing a block not yet held is allowed
    root_children = [e.text for e in tree.edges if e.parent == 0]
    assert root_children == ["grasp(blue block)", "grasp(red block)", "place(red block, bowl)"]


def test_search_respects_b_k_and_t() -> None:
    for beam, k, iterations in [(1, 1, 2), (2, 1, 3), (2, 2, 1), (3, 2, 5)]:
        model, result = _run("full", beam=beam, proposals=k, iterations=iterations)
        tree = result.tree
        assert tree.iterations <= iterations
        assert len(model.calls) <= beam * iterations
        assert all(width == max(k * 2, 4) for _, width in model.calls)  # min_beam 4
        assert all(len(n.children) <= k for n in tree.nodes)
        assert len(tree.nodes) <= 1 + iterations * beam * k
        assert max(n.depth for n in tree.nodes) <= iterations
        assert all(b <= beam * k for b in model.value_batches[1:])  # one V batch a step


def test_backup_keeps_q_the_mean_of_the_values_below() -> None:
    _, result = _run("full", iterations=1)
    root = result.tree.nodes[0]
    assert root.visits == 2 and root.q == pytest.approx((0.2 + 0.8) / 2)


def test_keep_cuts_the_pairs_of_an_iteration_by_score() -> None:
    _, result = _run("full", iterations=1, keep=1)
    assert [e.text for e in result.tree.edges] == ["grasp(blue block)"]


def test_params_are_validated_by_name() -> None:
    with pytest.raises(ValueError, match="alpha"):
        SearchParams(alpha=1.5)
    with pytest.raises(ValueError, match="beam"):
        SearchParams(beam=0)
    with pytest.raises(KeyError, match="known"):
        search(ScriptedModel(), GRAMMAR, "x", START, variant="forest")


def test_full_on_a_tiny_trained_model_prefers_the_branch_that_succeeded(tmp_path: Path) -> None:
    """Trained on both paths, the LM proposes red and blue about equally; V learned from the
    failures tells them apart, and the plan takes the red block."""
    data = synthetic.write(tmp_path / "sys2.jsonl", 6)
    train_planner(data, tmp_path / "run", synthetic.tiny_config("full"), progress=False)
    planner = load_checkpoint(tmp_path / "run")
    model = planner.search_model(max_node_tokens=64)
    root = PlanContext(synthetic.INSTRUCTION, START)
    (proposals,) = model.propose_edges([(root, START)], 2)
    assert {p.text for p in proposals} == {"grasp(red block)", "grasp(blue block)"}
    assert sum(p.probability for p in proposals) <= 1.0 + 1e-6
    # the grammar's bound on the beams (decoding.py) loses no proposal the filter keeps
    (unbounded,) = planner.search_model(grammar=None).propose_edges([(root, START)], 2)
    assert [(p.text, round(p.probability, 6)) for p in proposals] == [
        (p.text, round(p.probability, 6)) for p in unbounded
    ]
    red, blue = model.values(
        [
            (root.then("grasp(red block)"), holding("red")),
            (root.then("grasp(blue block)"), holding("blue")),
        ]
    )
    assert red > 0.5 > blue
    result = search(
        model,
        planner.grammar,
        synthetic.INSTRUCTION,
        START,
        variant="full",
        # the beam's proposals only: from 6 episodes (fewer than MIN_EXAMPLES) the grammar
        # learns no preconditions or roles, so a dead end's fill would take any pairing
        params=SearchParams(beam=2, proposals=2, iterations=3, fill=False),
    )
    assert result.plan[0] == START and len(result.plan) == 2 * len(result.edges) + 1
    assert result.edges[0] == "grasp(red block)"
    for node in result.tree.nodes:
        assert 0.0 <= node.value <= 1.0
    for edge in result.tree.edges:
        assert planner.grammar.check(edge.text, result.tree.nodes[edge.parent].scene) is None


def test_a_done_the_lm_barely_proposes_does_not_end_a_plan_where_v_is_flat() -> None:
    """V is 1 all along the red path: with a <done> leaf worth its parent's V, stopping
    while holding the red block would be worth as much as placing it. Scaled by P(<done>)
    against the best proposal there (0.05 vs 0.8), it is worth a sixteenth."""
    model = ScriptedModel()
    model.proposals[holding("red")] = [
        EdgeProposal("place(red block, bowl)", 0.8),
        EdgeProposal(DONE_EDGE, 0.05),
    ]
    model.value[holding("red")] = 1.0
    result = _plan(model, GRAMMAR, "full", params=SearchParams(beam=2, proposals=2, iterations=4))
    assert result.edges == ["grasp(red block)", "place(red block, bowl)"]
    done_leaves = [
        n
        for n in result.tree.nodes
        if n.terminal and result.tree.nodes[n.parent].scene == holding("red")  # type: ignore[index]
    ]
    assert done_leaves and done_leaves[0].value == pytest.approx(1.0 * 0.05 / 0.8)


def test_a_done_before_the_shortest_training_plan_is_refused_so_no_empty_plan_is_complete() -> None:
    """The LM can write nothing consistent at the root but <done> (as where a scene holds an
    object it cannot name): the search has no plan, where it used to return an empty plan
    reported complete. The same <done> after the shortest training plan's length is kept.
    (The beam's proposals only: filled from the grammar, the root would get a grasp.)"""
    model = ScriptedModel()
    model.proposals[START] = [EdgeProposal("fly(red block)", 0.5), EdgeProposal(DONE_EDGE, 0.1)]
    strict = replace(GRAMMAR, shortest_plan=2)
    beam_only = SearchParams(fill=False)
    result = _plan(model, strict, "full", params=beam_only)
    assert (result.edges, result.complete) == ([], False)
    assert [r.text for r in result.tree.rejected if r.reason.startswith("plan:")] == [DONE_EDGE]
    # two edges executed before this search: <done> is consistent again
    later = _plan(
        model,
        strict,
        "full",
        params=beam_only,
        history=["grasp(red block)", "place(red block, bowl)"],
    )
    assert later.complete


def test_a_node_whose_beam_fails_the_filter_is_filled_with_the_most_probable_consistent_edges() -> (
    None
):
    """Off its training scenes the LM can write only inconsistent edges from a node (here a
    grasp of a block that is not there, and a non-subgoal): without the fill the chain stops
    at a dead end; with it the node gets the consistent edges the beam missed, the most
    probable first by the LM's own score, marked as the grammar's."""
    grammar = replace(GRAMMAR, requires={"place": ["gripper grasped {0}"]})
    model = ScriptedModel()
    model.proposals[START] = [
        EdgeProposal("grasp(purple block)", 0.6),
        EdgeProposal("fly(red block)", 0.3),
    ]
    model.scores = {"grasp(red block)": 0.04, "grasp(blue block)": 0.02}
    stuck = _plan(model, grammar, "chain", params=SearchParams(fill=False))
    assert stuck.edges == [] and stuck.tree.nodes[0].dead_end
    chain = _plan(model, grammar, "chain")
    assert chain.edges == ["grasp(red block)", "place(red block, bowl)"] and chain.complete
    first = chain.tree.edges[0]
    assert (first.source, first.probability) == ("grammar", pytest.approx(0.04))
    assert [e.source for e in chain.tree.edges[1:]] == ["beam", "beam"]
    # only the consistent edges were scored: never place before a grasp, never a fly
    (asked,) = model.scored[0]
    assert asked[0] == START
    assert "grasp(red block)" in asked[1] and "grasp(blue block)" in asked[1]
    assert not [e for e in asked[1] if e.startswith(("place", "fly"))]
    # k = 2: the root keeps its two most probable consistent edges
    tree = _plan(model, grammar, "full", params=SearchParams(beam=1, proposals=2, iterations=1))
    assert [e.text for e in tree.tree.edges] == ["grasp(red block)", "grasp(blue block)"]


def test_the_fill_leaves_a_node_alone_whose_beam_gives_k_consistent_edges() -> None:
    model, result = _run("full", iterations=1)
    assert model.scored == []
    assert {e.source for e in result.tree.edges} == {"beam"}


def _mispredicting() -> ScriptedModel:
    """The world model writes the red block's place as if nothing happened: the gripper
    still holds it, and it is not in the bowl. The LM proposes the red block first."""
    model = ScriptedModel()
    model.proposals[START] = [EdgeProposal("grasp(red block)", 0.6)]
    model.next["place(red block, bowl)"] = holding("red")
    return model


def test_effects_are_learned_from_the_successes_and_the_policy_is_validated() -> None:
    assert LEARNED.adds["place"] == ["gripper open", "{0} inside {1}"]  # failures left out
    for variant in ("full", "tree", "chain"):
        assert _plan(ScriptedModel(), LEARNED, variant).params["effects"] == "repair"
    with pytest.raises(ValueError, match="effects"):
        SearchParams(effects="hope")


def test_a_repaired_child_holds_its_edge_s_effects_and_says_what_changed() -> None:
    chain = _plan(_mispredicting(), LEARNED, "chain", params=SearchParams(iterations=3))
    assert chain.edges[:2] == ["grasp(red block)", "place(red block, bowl)"]
    placed_node = chain.tree.nodes[2]
    assert "red block inside bowl" in placed_node.scene.splitlines()
    assert "gripper open at (20, 12)" in placed_node.scene.splitlines()  # its position kept
    # the block itself goes where every training place left it (position_effects.py)
    assert "red block at (60, 30) box [55 25 65 35]" in placed_node.scene.splitlines()
    assert placed_node.effects_missed == [
        "missing 'gripper open'",
        "missing 'red block inside bowl'",
        "still 'gripper grasped red block'",
        "moved 'red block' to (20, 12), learned (60, 30) within 0 px",
    ]
    assert "+ red block inside bowl" in placed_node.corrected
    assert "- gripper grasped red block" in placed_node.corrected
    # as predicted, the node still holds the block, and the chain places it again
    off = _plan(_mispredicting(), LEARNED, "chain", params=SearchParams(effects="off"))
    assert off.tree.nodes[2].scene == holding("red") and off.tree.nodes[2].corrected == []


def test_a_child_missing_its_effects_is_a_failure_under_fail_and_gone_under_prune() -> None:
    params = {"beam": 1, "proposals": 1, "iterations": 3}
    failed = _plan(_mispredicting(), LEARNED, "full", params=SearchParams(**params, effects="fail"))
    node = failed.tree.nodes[2]
    assert (node.value, node.dead_end, node.scene) == (0.0, True, holding("red"))
    assert not failed.complete and failed.tree.iterations == 2  # nothing left to expand
    pruned = _plan(
        _mispredicting(), LEARNED, "full", params=SearchParams(**params, effects="prune")
    )
    assert len(pruned.tree.nodes) == 2 and pruned.tree.nodes[1].dead_end
    (reason,) = [r.reason for r in pruned.tree.rejected if r.text == "place(red block, bowl)"]
    assert reason.startswith("effect: the predicted child has missing 'gripper open'")


def test_weakest_selection_passes_over_a_goal_like_leaf_behind_a_doomed_node() -> None:
    """V reads holding the blue block as doomed, yet the world model's end of that branch
    looks like a goal: line 8's argmax Q traces the plan from it, `weakest` does not."""
    model = ScriptedModel()
    model.value.update({holding("blue"): 0.05, fallen("blue"): 0.95, placed("red"): 0.9})
    params = SearchParams(beam=2, proposals=2, iterations=4)
    by_q = _plan(model, GRAMMAR, "full", params=params)
    assert by_q.edges == ["grasp(blue block)", "place(blue block, bowl)"]
    weakest = _plan(model, GRAMMAR, "full", params=replace(params, selection="weakest"))
    assert weakest.edges == ["grasp(red block)", "place(red block, bowl)"] and weakest.complete
    assert weakest.params["selection"] == "weakest"
    # the same search: only the pick differs
    assert [n.scene for n in weakest.tree.nodes] == [n.scene for n in by_q.tree.nodes]
    # every leaf is ranked by the rule the plan was picked with, the plan's leaf first
    for result in (by_q, weakest):
        leaves = result.tree.leaves()
        assert sorted(n.rank for n in leaves) == list(range(len(leaves)))  # type: ignore[type-var]
        assert result.tree.nodes[result.leaf].rank == 0
        assert all(n.rank is None for n in result.tree.nodes if n.children)
    rank_by_q = {n.id: n.rank for n in by_q.tree.leaves()}
    assert rank_by_q != {n.id: n.rank for n in weakest.tree.leaves()}


def test_tree_traces_a_complete_plan_over_a_more_confident_one_that_stops_short() -> None:
    """The LM is surer of the blue branch, which ends where nothing can follow (no
    proposal, no fill); the red one reaches <done>. A confidence says nothing of the steps
    not taken, so Tree plans the red one; Full still compares every leaf by V."""
    model = ScriptedModel()
    model.proposals[fallen("blue")] = []
    model.value.update({fallen("blue"): 0.9, placed("red"): 0.7})
    params = SearchParams(beam=2, proposals=2, iterations=4, fill=False)
    tree = _plan(model, GRAMMAR, "tree", params=params)
    assert tree.complete and tree.edges == ["grasp(red block)", "place(red block, bowl)"]
    blue = next(n for n in tree.tree.nodes if n.scene == fallen("blue"))
    assert blue.q > tree.value  # the partial plan's confidence is the higher one
    full = _plan(model, GRAMMAR, "full", params=params)
    assert not full.complete and full.edges[-1] == "place(blue block, bowl)"
