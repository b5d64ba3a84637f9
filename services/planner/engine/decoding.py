"""System 2's three calls on a backbone (section 3.4.3): edge proposals by beam search over
the LM head, the next node by greedy decoding (Algorithm 1 line 6, "create child n_c
(greedy)", every child of an iteration in one batch, written as a scene delta), and V from
the value head, batched.

P(e | n) is the product of the edge's token probabilities including its terminator (the
<node> that follows an ordinary edge, the <eos> after <done>), so the probabilities of all
finite edges sum to at most one. Beam search stops once `width` edges have finished and no
live beam can beat the worst of them (scores only fall as a beam grows).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import torch

from services.planner.engine.model import PlannerBackbone
from services.planner.engine.scene_delta import apply_delta
from services.planner.engine.search_model import EdgeProposal
from services.planner.engine.sequences import PlanContext, child_query, node_query
from services.planner.engine.tokenizer import TokenCodec


def _step(backbone: PlannerBackbone, ids: torch.Tensor, cache: Any) -> tuple[torch.Tensor, Any]:
    out = backbone.forward_planner(ids, cache)
    return torch.log_softmax(out.logits[:, -1].float(), dim=-1), out.cache


@torch.no_grad()
def batched_values(
    backbone: PlannerBackbone, queries: Sequence[list[int]], pad_id: int, batch_size: int = 32
) -> list[float]:
    """V at the last token of each query: right padding is harmless under causal attention."""
    out: list[float] = []
    for start in range(0, len(queries), batch_size):
        chunk = queries[start : start + batch_size]
        width = max(len(q) for q in chunk)
        ids = torch.full((len(chunk), width), pad_id, dtype=torch.long)
        for i, q in enumerate(chunk):
            ids[i, : len(q)] = torch.tensor(q)
        values = backbone.forward_planner(ids).values
        last = torch.tensor([len(q) - 1 for q in chunk])
        out += values[torch.arange(len(chunk)), last].tolist()
    return out


class LearnedSearchModel:
    """A `SearchModel` on a backbone (in eval mode: `load_checkpoint` returns it so) and its
    tokenizer. Edges are at most `max_edge_tokens` long, predicted nodes `max_node_tokens`."""

    def __init__(
        self,
        backbone: PlannerBackbone,
        tokenizer: TokenCodec,
        *,
        max_edge_tokens: int = 24,
        max_node_tokens: int = 256,
        value_batch_size: int = 32,
    ) -> None:
        self.backbone = backbone
        self.tok = tokenizer
        self.max_edge_tokens = max_edge_tokens
        self.max_node_tokens = max_node_tokens
        self.value_batch_size = value_batch_size
        self.terminators = torch.tensor([tokenizer.node_id, tokenizer.eos_id])
        self.terminator_ids = frozenset((tokenizer.node_id, tokenizer.eos_id))
        others = sorted(tokenizer.special_ids - {tokenizer.node_id, tokenizer.eos_id})
        self.blocked = torch.tensor(others)

    @property
    def limit(self) -> int:
        return self.backbone.context_length

    @torch.no_grad()
    def propose_edges(
        self, items: Sequence[tuple[PlanContext, str]], width: int
    ) -> list[list[EdgeProposal]]:
        """One beam search per (context, node), all run as one batch: the prompts go in
        left-padded together, and every live beam of every search takes its next token in
        the same forward pass. Each search keeps its own beams, finished edges and stopping
        rule, so its proposals are those it would find alone."""
        if not items:
            return []
        prompts = [node_query(self.tok, ctx, node, self.limit) for ctx, node in items]
        budgets = [min(self.max_edge_tokens, self.limit - len(p) - 1) for p in prompts]
        logp, cache, key_mask, position = self._prefill(prompts)
        searches = [_BeamSearch(width, budget) for budget in budgets]
        rows = [[q] for q in range(len(prompts))]  # each search's rows in the batch
        for step in range(max(budgets) + 1):
            logp[:, self.blocked] = -torch.inf
            if step == 0:  # an edge has at least one token
                logp[:, self.terminators] = -torch.inf
            index: list[int] = []
            tokens: list[int] = []
            for q, search in enumerate(searches):
                if search.over or not rows[q]:
                    rows[q] = []
                    continue
                kept = search.advance(logp[rows[q]], rows[q], step, self.terminator_ids)
                rows[q] = list(range(len(index), len(index) + len(kept)))
                index += [row for row, _ in kept]
                tokens += [token for _, token in kept]
            if not index:
                break
            index_t = torch.tensor(index)
            cache = self.backbone.reorder_cache(cache, index_t)
            key_mask = torch.cat(
                [key_mask[index_t], torch.ones(len(index), 1, dtype=torch.bool)], dim=1
            )
            position = position[index_t]
            out = self.backbone.forward_planner(
                torch.tensor(tokens)[:, None], cache, positions=position[:, None], key_mask=key_mask
            )
            logp, cache = torch.log_softmax(out.logits[:, -1].float(), dim=-1), out.cache
            position = position + 1
        return [self._distinct(search.finished, width) for search in searches]

    def _prefill(
        self, prompts: list[list[int]]
    ) -> tuple[torch.Tensor, Any, torch.Tensor, torch.Tensor]:
        """Left-padded prompts in one forward: the last position's log-probabilities, the
        cache, the key mask (False on padding) and each row's next position."""
        width = max(len(p) for p in prompts)
        pads = torch.tensor([width - len(p) for p in prompts])
        ids = torch.full((len(prompts), width), self.tok.pad_id, dtype=torch.long)
        for i, p in enumerate(prompts):
            ids[i, width - len(p) :] = torch.tensor(p)
        steps = torch.arange(width)[None, :]
        key_mask = steps >= pads[:, None]
        positions = (steps - pads[:, None]).clamp(min=0)
        out = self.backbone.forward_planner(ids, None, positions=positions, key_mask=key_mask)
        logp = torch.log_softmax(out.logits[:, -1].float(), dim=-1)
        return logp, out.cache, key_mask, torch.tensor([len(p) for p in prompts])

    def _distinct(self, finished: list[tuple[float, list[int]]], width: int) -> list[EdgeProposal]:
        """Token sequences that decode to the same text are one edge: their mass adds up."""
        mass: dict[str, float] = {}
        for score, ids in finished:
            text = self.tok.decode(ids).strip()
            mass[text] = mass.get(text, 0.0) + math.exp(score)
        ranked = sorted(mass.items(), key=lambda kv: (-kv[1], kv[0]))
        return [EdgeProposal(text, p) for text, p in ranked[:width]]

    @torch.no_grad()
    def predict_nodes(self, items: Sequence[tuple[PlanContext, str, str]]) -> list[str]:
        """Every child of the batch decoded together (left-padded prompts, greedy), each as a
        scene delta that is then applied to its parent (scene_delta.py)."""
        out: list[str] = []
        for start in range(0, len(items), self.value_batch_size):
            chunk = items[start : start + self.value_batch_size]
            prompts = [child_query(self.tok, c, n, e, self.limit) for c, n, e in chunk]
            deltas = self._greedy_batch(prompts)
            out += [apply_delta(node, d) for (_, node, _), d in zip(chunk, deltas, strict=True)]
        return out

    def _greedy_batch(self, prompts: list[list[int]]) -> list[str]:
        budget = min(self.max_node_tokens, self.limit - max(len(p) for p in prompts))
        logp, cache, key_mask, next_position = self._prefill(prompts)
        stops = torch.tensor(sorted(self.tok.special_ids))
        finished = torch.zeros(len(prompts), dtype=torch.bool)
        decoded: list[list[int]] = [[] for _ in prompts]
        for _ in range(budget):
            logp[:, [self.tok.pad_id, self.tok.bos_id]] = -torch.inf
            tokens = logp.argmax(dim=-1)
            finished |= torch.isin(tokens, stops)
            if bool(finished.all()):
                break
            for i in torch.nonzero(~finished).flatten().tolist():
                decoded[i].append(int(tokens[i]))
            if int(next_position.max()) >= self.limit:
                break
            key_mask = torch.cat([key_mask, torch.ones(len(prompts), 1, dtype=torch.bool)], 1)
            out = self.backbone.forward_planner(
                tokens[:, None], cache, positions=next_position[:, None], key_mask=key_mask
            )
            logp, cache = torch.log_softmax(out.logits[:, -1].float(), dim=-1), out.cache
            next_position = next_position + 1
        return [self.tok.decode(d) for d in decoded]

    @torch.no_grad()
    def values(self, items: Sequence[tuple[PlanContext, str]]) -> list[float]:
        queries = [node_query(self.tok, ctx, node, self.limit) for ctx, node in items]
        return batched_values(self.backbone, queries, self.tok.pad_id, self.value_batch_size)


class _BeamSearch:
    """One query's beam search state: live beams with their log-probabilities, and the
    finished edges (a beam that emitted a terminator). It stops once `width` edges have
    finished and no live beam can beat the worst of them (scores only fall as a beam grows),
    or after `budget` tokens."""

    def __init__(self, width: int, budget: int) -> None:
        self.width = width
        self.budget = budget
        self.beams: list[list[int]] = [[]]
        self.scores = torch.zeros(1)
        self.finished: list[tuple[float, list[int]]] = []
        self.over = False

    def advance(
        self, logp: torch.Tensor, rows: list[int], step: int, terminators: frozenset[int]
    ) -> list[tuple[int, int]]:
        """Take this step's log-probabilities (one row per live beam, in `rows` of the
        batch); return the (batch row, token) of each beam that goes on."""
        total = (self.scores[:, None] + logp).flatten()
        top = total.topk(min(2 * self.width, total.numel()))
        keep: list[tuple[int, int]] = []
        beams: list[list[int]] = []
        scores: list[float] = []
        for score, flat in zip(top.values.tolist(), top.indices.tolist(), strict=True):
            beam, token = divmod(flat, logp.shape[1])
            if score == -float("inf"):
                break
            if token in terminators:
                self.finished.append((score, self.beams[beam]))
            elif len(keep) < self.width and step < self.budget:
                keep.append((rows[beam], token))
                beams.append([*self.beams[beam], token])
                scores.append(score)
        self.finished.sort(key=lambda f: -f[0])
        del self.finished[self.width :]
        enough = len(self.finished) >= self.width and (
            not scores or scores[0] <= self.finished[-1][0]
        )
        if not keep or enough:
            self.over = True
            return []
        self.beams, self.scores = beams, torch.tensor(scores)
        return keep
