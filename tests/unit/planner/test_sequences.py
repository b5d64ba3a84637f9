"""The shared token layout of training traces and search queries."""

from __future__ import annotations

import pytest

from services.planner.engine.data.dataset import transitions_from_rows
from services.planner.engine.text.scene_delta import apply_delta
from services.planner.engine.text.sequences import (
    EDGE_ALLOWANCE,
    child_query,
    fitted_prefix,
    node_query,
    transition_sequence,
)
from services.planner.engine.text.tokenizer import PlannerTokenizer
from services.planner.engine.training.training_data import build_items
from shared.scene_text import DONE_EDGE
from tests.unit.planner import synthetic


def test_a_trace_starts_with_the_search_queries_of_its_node_and_edge() -> None:
    tok = PlannerTokenizer.from_sys2_rows(synthetic.rows(2))
    t = transitions_from_rows(synthetic.rows(2))[1]
    seq = transition_sequence(tok, t.context, t.node, t.edge, t.next_node, 512)
    query = node_query(tok, t.context, t.node, 512)
    assert seq.ids[: len(query)] == query and seq.value_position == len(query) - 1
    child = child_query(tok, t.context, t.node, t.edge, 512)
    assert seq.ids[: len(child)] == child
    assert seq.ids[-1] == tok.eos_id
    targets = [i for i, m in zip(seq.ids, seq.loss_mask, strict=True) if m]
    delta = tok.decode(targets)[len(t.edge) :]
    assert tok.decode(targets).startswith(t.edge)
    assert apply_delta(t.node, delta) == t.next_node  # the world model writes only the change
    assert t.context.history == ("grasp(red block)",)


def test_old_history_goes_first_then_the_scene_when_the_context_is_short() -> None:
    tok = PlannerTokenizer.from_sys2_rows(synthetic.rows(2))
    t = transitions_from_rows(synthetic.rows(2))[1]
    node_ids = tok.encode(t.node)
    tail = 2 * len(node_ids) + EDGE_ALLOWANCE + 4
    full = fitted_prefix(tok, t.context, node_ids, 10_000)
    assert "grasp(red block)" in tok.decode(full) and synthetic.START in tok.decode(full)
    no_history = tok.decode(fitted_prefix(tok, t.context, node_ids, len(full) + tail - 1))
    assert "grasp(red block)" not in no_history and synthetic.START in no_history
    minimal = fitted_prefix(tok, t.context, node_ids, len(node_ids) + 20)
    assert tok.decode(minimal) == synthetic.INSTRUCTION
    with pytest.raises(ValueError, match="context_length"):
        fitted_prefix(tok, t.context, node_ids, len(node_ids))


def test_training_and_search_see_the_same_prefix_of_a_node() -> None:
    tok = PlannerTokenizer.from_sys2_rows(synthetic.rows(2))
    for t in transitions_from_rows(synthetic.rows(2)):
        for limit in (512, 120, 100):
            seq = transition_sequence(tok, t.context, t.node, t.edge, t.next_node, limit)
            query = node_query(tok, t.context, t.node, limit)
            assert seq.ids[: seq.value_position + 1] == query and len(seq.ids) <= limit


def test_episode_ends_add_boundary_items() -> None:
    tok = PlannerTokenizer.from_sys2_rows(synthetic.rows(2))
    items = build_items(transitions_from_rows(synthetic.rows(2)), tok, 512)
    # per episode: 2 transitions + one boundary item (goal with <done>, or failure)
    assert len(items) == 6
    goal, failure = items[2], items[5]
    assert goal.fixed_target == 1.0 and DONE_EDGE in tok.decode(goal.sequence.ids)
    assert failure.fixed_target == 0.0 and not any(failure.sequence.loss_mask)
    assert items[0].next_query is not None and items[1].next_query is None
