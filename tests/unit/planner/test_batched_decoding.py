"""Batched world-model decoding (left-padded prompts with a key mask) is the same function as
decoding each prompt alone."""

from __future__ import annotations

import copy
import math
from typing import Any

import torch

from services.planner.engine.data.dataset import grammar_examples, transitions_from_rows
from services.planner.engine.grammar.subgoal_grammar import SubgoalGrammar
from services.planner.engine.model.drafter import NgramDrafter
from services.planner.engine.model.tiny import BackboneConfig, TinyCausalPlanner
from services.planner.engine.search.decoding import EDGE_SLACK, LearnedSearchModel
from services.planner.engine.text.scene_delta import apply_delta
from services.planner.engine.text.sequences import PlanContext, child_query, node_query
from services.planner.engine.text.tokenizer import PlannerTokenizer
from tests.unit.planner import synthetic


def _model() -> tuple[TinyCausalPlanner, PlannerTokenizer]:
    tok = PlannerTokenizer.from_sys2_rows(synthetic.rows(2))
    torch.manual_seed(5)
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


def test_a_grammar_ends_each_beam_search_at_its_node_s_longest_edge() -> None:
    """With the grammar, each node's beam search is the one with `max_edge_tokens` set to
    the tokens of the node's longest edge plus the slack; on this untrained model that cuts
    beams the unbounded search would have finished."""
    model, tok = _model()
    grammar = SubgoalGrammar.from_examples(
        grammar_examples(transitions_from_rows(synthetic.rows(4)))
    )
    ctx = PlanContext(synthetic.INSTRUCTION, synthetic.START)
    items = [(ctx, synthetic.START), (ctx.then("grasp(blue block)"), synthetic.holding("blue"))]
    bounded = LearnedSearchModel(model, tok, grammar=grammar).propose_edges(items, 6)
    free = LearnedSearchModel(model, tok).propose_edges(items, 6)
    assert bounded != free
    for item, proposals in zip(items, bounded, strict=True):
        longest = grammar.longest_edge(item[1], lambda e: len(tok.encode(e)))
        assert longest is not None
        budget = len(tok.encode(longest)) + EDGE_SLACK
        alone = LearnedSearchModel(model, tok, max_edge_tokens=budget).propose_edges([item], 6)
        assert [p.text for p in proposals] == [p.text for p in alone[0]]
        for a, b in zip(proposals, alone[0], strict=True):
            assert abs(a.probability - b.probability) < 1e-5


def test_scored_edges_are_the_product_of_their_token_probabilities_with_the_terminator() -> None:
    """score_edges (the search's fill) on the kept prompts, batched, equals a plain forward
    over the node query and the edge: the first token's terminators masked as in the beam,
    an edge ended by <node>, <done> by <eos>."""
    model, tok = _model()
    search = LearnedSearchModel(model, tok, value_batch_size=2)  # rows over several batches
    ctx = PlanContext(synthetic.INSTRUCTION, synthetic.START)
    blue = ctx.then("grasp(blue block)")
    items = [
        (ctx, synthetic.START, ["grasp(red block)", "grasp(blue block)", "<done>"]),
        (blue, synthetic.holding("blue"), ["place(blue block, bowl)"]),
        (ctx, synthetic.START, []),
    ]
    scored = search.score_edges(items)
    assert [len(s) for s in scored] == [3, 1, 0]
    for (c, node, edges), probabilities in zip(items, scored, strict=True):
        query = node_query(tok, c, node, model.context_length)
        for edge, probability in zip(edges, probabilities, strict=True):
            end = tok.eos_id if edge == "<done>" else tok.node_id
            target = [*tok.encode(edge), end]
            ids = torch.tensor([query + target[:-1]])
            with torch.no_grad():
                logits = model.forward_planner(ids).logits[0].float()
            logp = torch.log_softmax(logits, dim=-1)
            first = logp[len(query) - 1].clone()
            first[[tok.node_id, tok.eos_id]] = -torch.inf
            total = float(first[target[0]]) + sum(
                float(logp[len(query) - 1 + j, t]) for j, t in enumerate(target[1:], start=1)
            )
            assert math.isclose(probability, math.exp(total), rel_tol=1e-4)
    # the beam's own proposals, where the text is its one spelling, score as the beam did
    (proposals,) = search.propose_edges([(ctx, synthetic.START)], 4)
    again = search.score_edges([(ctx, synthetic.START, [p.text for p in proposals])])[0]
    for proposal, probability in zip(proposals, again, strict=True):
        assert probability <= proposal.probability * (1 + 1e-4)


def test_spellings_of_one_edge_are_one_proposal_with_their_mass_added() -> None:
    model, tok = _model()
    search = LearnedSearchModel(model, tok)
    spaced = tok.encode("grasp( red block)")
    written = tok.encode("grasp(red block)")
    assert spaced != written
    other = tok.encode("grasp(blue block)")
    finished = [(math.log(0.3), spaced), (math.log(0.25), other), (math.log(0.2), written)]
    proposals = search._distinct(finished, width=2)
    assert [p.text for p in proposals] == ["grasp(red block)", "grasp(blue block)"]
    assert math.isclose(proposals[0].probability, 0.5)


def test_drafted_decoding_is_greedy_decoding_in_fewer_forwards() -> None:
    model, tok = _model()
    budget = 12
    ctx = PlanContext(synthetic.INSTRUCTION, synthetic.START)
    items = [
        (ctx, synthetic.START, "grasp(red block)"),
        (ctx.then("grasp(blue block)"), synthetic.holding("blue"), "place(blue block, bowl)"),
        (ctx, synthetic.START, "grasp(blue block)"),
    ]
    plain = [_greedy_without_cache(model, tok, item, budget) for item in items]
    # a drafter that knows what this model writes (its table built from the model's own
    # greedy tokens) and one that only ever drafts padding, which decoding never chooses
    written = [_greedy_ids(model, tok, item, budget) for item in items]
    knowing = NgramDrafter.build(written, tok.special_ids)
    wrong = NgramDrafter(1, {(t,): tok.pad_id for t in range(len(tok))}, stops=())
    forwards = {}
    for name, drafter in (("none", None), ("knowing", knowing), ("wrong", wrong)):
        search = LearnedSearchModel(model, tok, max_node_tokens=budget, drafter=drafter)
        calls = _count_forwards(search)
        assert search.predict_nodes(items) == plain, name
        forwards[name] = calls[0]
    assert forwards["knowing"] < forwards["none"]
    assert forwards["wrong"] == forwards["none"]


def _greedy_ids(model: TinyCausalPlanner, tok: PlannerTokenizer, item: tuple, budget: int) -> list:
    """The child query's edge and `<node>`, then the tokens greedy decoding writes."""
    ctx, node, edge = item
    ids = child_query(tok, ctx, node, edge, model.context_length)
    start = len(ids) - len(tok.encode(edge)) - 1
    for _ in range(budget):
        logits = model(torch.tensor([ids])).logits[0, -1].detach()
        logits[[tok.pad_id, tok.bos_id]] = -torch.inf
        ids.append(int(logits.argmax()))
        if ids[-1] in tok.special_ids:
            break
    return ids[start:]


def _count_forwards(search: LearnedSearchModel) -> list[int]:
    """Count the search's forward passes (the instance's method wrapped, the model as is)."""
    calls = [0]
    forward = type(search.backbone).forward_planner
    backbone = search.backbone

    def counted(*args: Any, **kwargs: Any) -> Any:
        calls[0] += 1
        return forward(backbone, *args, **kwargs)  # type: ignore[arg-type]

    search.backbone = copy.copy(backbone)
    search.backbone.forward_planner = counted  # type: ignore[method-assign]
    return calls
