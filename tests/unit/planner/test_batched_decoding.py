"""Batched world-model decoding (left-padded prompts with a key mask) is the same function as
decoding each prompt alone."""

from __future__ import annotations

from typing import Any

import pytest
import torch

from services.planner.engine.decoding import LearnedSearchModel
from services.planner.engine.model import BackboneConfig, TinyCausalPlanner
from services.planner.engine.scene_delta import apply_delta
from services.planner.engine.sequences import PlanContext, child_query, node_query
from services.planner.engine.tokenizer import PlannerTokenizer
from tests.unit.planner import synthetic


def _model() -> tuple[TinyCausalPlanner, PlannerTokenizer]:
    tok = PlannerTokenizer.from_sys2_rows(synthetic.rows(2))
    torch.manual_seed(3)
    model = TinyCausalPlanner(BackboneConfig(vocab_size=len(tok), d_model=32, n_layers=2))
    return model.eval(), tok


def test_padded_rows_see_the_same_logits_as_unpadded_ones() -> None:
    model, _ = _model()
    short = torch.tensor([[5, 6, 7]])
    long = torch.tensor([[9, 8, 5, 6, 7]])
    alone = model.forward_planner(short).logits[0, -1]
    ids = torch.cat([torch.tensor([[0, 0]]), short], dim=1)
    batch = torch.cat([ids, long])
    key_mask = torch.tensor([[False, False, True, True, True], [True] * 5])
    positions = torch.tensor([[0, 0, 0, 1, 2], [0, 1, 2, 3, 4]])
    out = model.forward_planner(batch, positions=positions, key_mask=key_mask)
    assert torch.allclose(out.logits[0, -1], alone, atol=1e-5)
    assert torch.allclose(out.logits[1, -1], model.forward_planner(long).logits[0, -1], atol=1e-5)


def test_batched_children_equal_children_decoded_one_by_one() -> None:
    model, tok = _model()
    search = LearnedSearchModel(model, tok, max_node_tokens=12)
    ctx = PlanContext(synthetic.INSTRUCTION, synthetic.START)
    items = [
        (ctx, synthetic.START, "grasp(red block)"),
        (ctx.then("grasp(blue block)"), synthetic.holding("blue"), "place(blue block, bowl)"),
        (ctx, synthetic.START, "grasp(blue block)"),
    ]
    together = search.predict_nodes(items)
    alone = [
        LearnedSearchModel(model, tok, max_node_tokens=12).predict_nodes([i])[0] for i in items
    ]
    assert together == alone
    # ... and what decoding without any cache gives: the kept prompts, the joined caches
    # with padding between prompt and edge, and the grown buffers change nothing
    assert together == [_greedy_without_cache(model, tok, item, 12) for item in items]
    assert search.predict_nodes(items) == together  # again, from the kept prompts
    copied = LearnedSearchModel(model, tok, max_node_tokens=12, shared_prompts=False)
    assert copied.predict_nodes(items) == together  # each row with its own prompt copy


def _greedy_without_cache(
    model: TinyCausalPlanner, tok: PlannerTokenizer, item: tuple, budget: int
) -> str:
    ctx, node, edge = item
    ids = child_query(tok, ctx, node, edge, model.context_length)
    decoded: list[int] = []
    for _ in range(budget):
        logits = model(torch.tensor([ids + decoded])).logits[0, -1].detach()
        logits[[tok.pad_id, tok.bos_id]] = -torch.inf
        token = int(logits.argmax())
        if token in tok.special_ids:
            break
        decoded.append(token)
    return apply_delta(node, tok.decode(decoded))


def test_values_from_kept_prompts_equal_a_plain_forward() -> None:
    model, tok = _model()
    search = LearnedSearchModel(model, tok)
    ctx = PlanContext(synthetic.INSTRUCTION, synthetic.START)
    items = [
        (ctx, synthetic.START),
        (ctx.then("grasp(blue block)"), synthetic.holding("blue")),
        (ctx.then("grasp(red block)"), synthetic.holding("red")),
    ]
    plain = [
        float(
            model(torch.tensor([node_query(tok, c, n, model.context_length)]))
            .values[0, -1]
            .detach()
        )
        for c, n in items
    ]
    for got in (search.values(items), search.values(items[::-1])[::-1]):
        assert all(abs(a - b) < 1e-5 for a, b in zip(got, plain, strict=True))


def test_batched_beam_searches_propose_what_each_proposes_alone() -> None:
    model, tok = _model()
    search = LearnedSearchModel(model, tok, max_edge_tokens=10)
    ctx = PlanContext(synthetic.INSTRUCTION, synthetic.START)
    items = [
        (ctx, synthetic.START),
        (ctx.then("grasp(blue block)"), synthetic.holding("blue")),
        (ctx.then("grasp(red block)"), synthetic.holding("red")),
    ]
    search.values(items[1:2])  # one prompt kept already, the others new
    together = search.propose_edges(items, 4)
    alone = [
        LearnedSearchModel(model, tok, max_edge_tokens=10).propose_edges([i], 4)[0] for i in items
    ]
    assert [[p.text for p in ps] for ps in together] == [[p.text for p in ps] for ps in alone]
    for batched, single in zip(together, alone, strict=True):
        for a, b in zip(batched, single, strict=True):
            assert abs(a.probability - b.probability) < 1e-5
    assert all(together)  # an untrained model still proposes
    copied = LearnedSearchModel(model, tok, max_edge_tokens=10, shared_prompts=False)
    assert [[p.text for p in ps] for ps in copied.propose_edges(items, 4)] == [
        [p.text for p in ps] for ps in together
    ]


def shared_prefix_matches_repeated_rows(model: Any, vocab: int) -> None:
    """A forward on `share_prefix` of two prompts, three rows each, equals one on the joined
    prompts with each row repeated, before and after the rows take one another's places
    within their groups (as beams do)."""
    first, second = torch.randint(0, vocab, (1, 5)), torch.randint(0, vocab, (1, 8))
    kept = []
    for prompt in (first, second):
        cache = model.forward_planner(prompt).cache
        kept.append(model.cache_rows(cache, torch.ones(1, prompt.shape[1], dtype=torch.bool))[0])
    width, group, lengths = 8, 3, torch.tensor([5, 8])
    slots = torch.arange(2).repeat_interleave(group)
    prompt_mask = torch.arange(width)[None] >= (width - lengths)[:, None]
    key_mask = torch.cat([prompt_mask[slots], torch.ones(6, 2, dtype=torch.bool)], 1)
    positions = lengths[slots][:, None] + torch.arange(2)
    tails = torch.randint(0, vocab, (6, 2))
    shared = model.forward_planner(
        tails, model.share_prefix(kept, width, group), positions=positions, key_mask=key_mask
    )
    repeated = model.reorder_cache(model.join_caches(kept, width), slots)
    plain = model.forward_planner(tails, repeated, positions=positions, key_mask=key_mask)
    assert torch.allclose(shared.logits, plain.logits, atol=1e-5)
    index = torch.tensor([1, 1, 0, 5, 3, 4])
    key_mask = torch.cat([key_mask[index], torch.ones(6, 1, dtype=torch.bool)], 1)
    step = torch.randint(0, vocab, (6, 1))
    after = [
        model.forward_planner(
            step,
            model.reorder_cache(out.cache, index, from_position=width),
            positions=(positions[:, -1:] + 1)[index],
            key_mask=key_mask,
        ).logits
        for out in (shared, plain)
    ]
    assert torch.allclose(after[0], after[1], atol=1e-5)
    with pytest.raises(ValueError, match="their group"):
        model.reorder_cache(shared.cache, torch.tensor([3, 1, 2, 0, 4, 5]))


def test_a_shared_prefix_cache_is_the_prompt_repeated_per_row() -> None:
    model, tok = _model()
    with torch.no_grad():
        shared_prefix_matches_repeated_rows(model, len(tok))
