"""System 2's three calls on a backbone (section 3.4.3): edge proposals by beam search over
the LM head, the next node by greedy decoding (Algorithm 1 line 6, "create child n_c
(greedy)", every child of an iteration in one batch, written as a scene delta), and V from
the value head, batched.

P(e | n) is the product of the edge's token probabilities including its terminator (the
<node> that follows an ordinary edge, the <eos> after <done>), so the probabilities of all
finite edges sum to at most one. Beam search stops once `width` edges have finished and no
live beam can beat the worst of them (scores only fall as a beam grows), or when its beams
are longer than any edge the filter could let through in that node (given a grammar:
`SubgoalGrammar.longest_edge`, plus `EDGE_SLACK` tokens for stray spaces).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Sequence

import torch

from services.planner.engine.data.novel_names import NameAliases, vocabulary_knows
from services.planner.engine.grammar.subgoal_grammar import SubgoalGrammar
from services.planner.engine.model.backbone import PlannerBackbone
from services.planner.engine.model.drafter import NgramDrafter
from services.planner.engine.search.beam_search import BeamSearch, ExtendedRows, PromptState
from services.planner.engine.search.search_model import EdgeProposal
from services.planner.engine.text.scene_delta import apply_delta
from services.planner.engine.text.sequences import PlanContext, child_query, node_query
from services.planner.engine.text.tokenizer import TokenCodec
from shared.scene_text import DONE_EDGE, canonical_edge, scene_entities

# Tokens a beam may run past the node's longest consistent edge: a spelling with stray
# spaces (`insert( small charger, ...)`) is the same edge once canonical, a token longer.
EDGE_SLACK = 2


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
    tokenizer. Edges are at most `max_edge_tokens` long, predicted nodes `max_node_tokens`.
    With the checkpoint's `grammar`, a beam also ends once it is longer than any edge the
    consistency filter could accept from its node: before, a quarter of the beam searches
    of a K = 4 plug insertion search ran to `max_edge_tokens` (24) on beams the filter
    would reject, twice the longest edge, and each batch runs as long as its longest.
    Its calls run in inference mode (its kept prompts are never trained through), which was
    7% of a K = 4 search against no_grad: a search is ~300 forwards of small ops."""

    def __init__(
        self,
        backbone: PlannerBackbone,
        tokenizer: TokenCodec,
        *,
        max_edge_tokens: int = 24,
        max_node_tokens: int = 256,
        value_batch_size: int = 32,
        prompt_cache_size: int = 128,
        drafter: NgramDrafter | None = None,
        draft_tokens: int = 6,
        grammar: SubgoalGrammar | None = None,
    ) -> None:
        self.backbone = backbone
        self.tok = tokenizer
        self.grammar = grammar
        self._edge_budgets: dict[tuple[frozenset[str], NameAliases], int] = {}
        self.drafter = drafter
        self.draft_tokens = draft_tokens
        self.draft_context = drafter.order if drafter is not None else 1
        self.stop_ids = frozenset(tokenizer.special_ids)
        self.max_edge_tokens = max_edge_tokens
        self.max_node_tokens = max_node_tokens
        self.value_batch_size = value_batch_size
        self.terminators = torch.tensor([tokenizer.node_id, tokenizer.eos_id])
        self.terminator_ids = frozenset((tokenizer.node_id, tokenizer.eos_id))
        others = sorted(tokenizer.special_ids - {tokenizer.node_id, tokenizer.eos_id})
        self.blocked = torch.tensor(others)
        # Every call of a search starts from a node query: V(n) of a new child, the edge
        # proposals from it when it is selected later, and the world model's prompts, which
        # are that query plus the edge. Each query is run once and kept (least recently used
        # out first; ~1 MB each for the embedded model), so a search computes a node's
        # prompt once instead of three times; prefills were most of a search's time.
        self.prompt_cache_size = prompt_cache_size
        self._prompts: OrderedDict[tuple[int, ...], PromptState] = OrderedDict()
        # Name words the vocabulary lacks are read and written as placeholders
        # (novel_names.py); None for a vocabulary without them (trained before them) or a
        # tokenizer without a vocabulary list.
        vocabulary = getattr(tokenizer, "vocabulary", None)
        self.knows = vocabulary_knows(vocabulary) if vocabulary is not None else None

    def aliases(self, ctx: PlanContext, node: str) -> NameAliases:
        """The placeholders of one item's unseen names (the same for every call of a search:
        they depend on the episode's names only)."""
        if self.knows is None:
            return NameAliases()
        return NameAliases.for_texts([ctx.scene, node], self.knows)

    @property
    def limit(self) -> int:
        return self.backbone.context_length

    @torch.inference_mode()
    def propose_edges(
        self, items: Sequence[tuple[PlanContext, str]], width: int
    ) -> list[list[EdgeProposal]]:
        """One beam search per (context, node), all run as one batch: every live beam of
        every search takes its next token in the same forward pass. Each search keeps its
        own beams, finished edges and stopping rule, so its proposals are those it would find
        alone. Each search owns `width` rows for the whole search, all continuing its prompt,
        which is kept once for them (`share_prompts`), so the beams of a prompt only ever
        take one another's rows and a step moves the few edge tokens of the cache."""
        if not items:
            return []
        aliases = [self.aliases(ctx, node) for ctx, node in items]
        prompts = [
            node_query(self.tok, a.hide_context(ctx), a.hide_scene(node), self.limit)
            for a, (ctx, node) in zip(aliases, items, strict=True)
        ]
        budgets = [
            min(self.max_edge_tokens, self._edge_budget(a, node), self.limit - len(p) - 1)
            for a, (_, node), p in zip(aliases, items, prompts, strict=True)
        ]
        states = self._prompt_states(prompts)
        slots = torch.arange(len(prompts)).repeat_interleave(width)
        cache = self.backbone.share_prompts([s.cache for s in states], width)
        logp = torch.stack([s.logp for s in states])[slots]
        position = torch.tensor([s.length for s in states])[slots]
        key_mask = torch.zeros(len(slots), 0, dtype=torch.bool)
        searches = [BeamSearch(width, budget) for budget in budgets]
        live = [[q * width] for q in range(len(prompts))]  # each search's live rows
        for step in range(max(budgets) + 1):
            logp[:, self.blocked] = -torch.inf
            if step == 0:  # an edge has at least one token
                logp[:, self.terminators] = -torch.inf
            index = list(range(len(slots)))  # rows of searches that are over stay put
            tokens = [self.tok.pad_id] * len(slots)
            for q, search in enumerate(searches):
                if search.over:
                    continue
                kept = search.advance(logp[live[q]], live[q], step, self.terminator_ids)
                first = q * width
                for i in range(width):  # spare rows repeat a beam; their output is unread
                    row, token = kept[i] if i < len(kept) else kept[0] if kept else (first, 0)
                    index[first + i], tokens[first + i] = row, token
                live[q] = list(range(first, first + len(kept)))
            if all(search.over for search in searches):
                break
            index_t = torch.tensor(index)
            cache = self.backbone.reorder_cache(cache, index_t)
            key_mask = torch.cat(
                [key_mask[index_t], torch.ones(len(index), 1, dtype=torch.bool)], dim=1
            )
            position = position[index_t]
            out = self.backbone.forward_planner(
                torch.tensor(tokens)[:, None],
                cache,
                positions=position[:, None],
                key_mask=key_mask,
                with_values=False,
            )
            logp, cache = torch.log_softmax(out.logits[:, -1].float(), dim=-1), out.cache
            position = position + 1
        return [
            [
                EdgeProposal(a.restore(e.text), e.probability)
                for e in self._distinct(s.finished, width)
            ]
            for a, s in zip(aliases, searches, strict=True)
        ]

    def _edge_budget(self, aliases: NameAliases, node: str) -> int:
        """Tokens of the longest edge the grammar could accept from `node`, as the beam
        writes it (unseen names hidden), plus the slack; `max_edge_tokens` without a
        grammar. Kept per set of names: the bound depends on them alone."""
        if self.grammar is None:
            return self.max_edge_tokens
        key = (scene_entities(node), aliases)
        if key not in self._edge_budgets:
            longest = self.grammar.longest_edge(
                node, lambda e: len(self.tok.encode(aliases.hide(e)))
            )
            self._edge_budgets[key] = (
                self.max_edge_tokens
                if longest is None
                else len(self.tok.encode(aliases.hide(longest))) + EDGE_SLACK
            )
        return self._edge_budgets[key]

    @torch.inference_mode()
    def score_edges(
        self, items: Sequence[tuple[PlanContext, str, Sequence[str]]]
    ) -> list[list[float]]:
        """P(e | n) of given edges from each (context, node), by teacher forcing: the product
        of the edge's token probabilities and its terminator's, the score the beam search
        gives the same tokens (the edge as the tokenizer writes it; the beam adds up the
        other spellings of an edge it finds). Every edge of the batch in one forward per
        `value_batch_size` rows, on the node queries kept from the proposals."""
        prompts: list[list[int]] = []
        rows: list[tuple[int, list[int]]] = []  # (prompt, edge tokens and terminator)
        for ctx, node, edges in items:
            a = self.aliases(ctx, node)
            prompts.append(
                node_query(self.tok, a.hide_context(ctx), a.hide_scene(node), self.limit)
            )
            for edge in edges:
                end = self.tok.eos_id if edge == DONE_EDGE else self.tok.node_id
                rows.append((len(prompts) - 1, [*self.tok.encode(a.hide(edge)), end]))
        states = self._prompt_states(prompts) if rows else []
        scores: list[float] = []
        for start in range(0, len(rows), self.value_batch_size):
            chunk = rows[start : start + self.value_batch_size]
            inputs = [t[:-1] for _, t in chunk]  # an edge has a token before its terminator
            run = self._extend([states[q] for q, _ in chunk], inputs, every_position=True)
            span = run.logp.shape[1]
            for i, (q, tokens) in enumerate(chunk):
                first = states[q].logp.clone()
                first[self.terminators] = -torch.inf  # as the beam's first step
                total = float(first[tokens[0]])
                columns = range(span - len(inputs[i]), span)
                total += sum(
                    float(run.logp[i, c, t]) for c, t in zip(columns, tokens[1:], strict=True)
                )
                scores.append(math.exp(total))
        out: list[list[float]] = []
        taken = iter(scores)
        for _, _, edges in items:
            out.append([next(taken) for _ in edges])
        return out

    def _extend(
        self, states: list[PromptState] | None, tails: list[list[int]], every_position: bool = False
    ) -> ExtendedRows:
        """Run each row's `tails` tokens after its kept prompt (`states`; None: from the
        start) in one forward. The rows are left-padded, and a row's padding sits between
        its prompt and its tail, so kept caches are joined as they are. (The prompts are
        copied into every row here: sharing them, as the beam search does, made these
        prefills and the world model's few-row steps slower, bench/planner_attention.py.)"""
        lengths = torch.zeros(len(tails), dtype=torch.long)
        cache, key_mask = None, torch.zeros(len(tails), 0, dtype=torch.bool)
        if states is not None:
            lengths = torch.tensor([s.length for s in states])
            width = int(lengths.max())
            cache = self.backbone.join_caches([s.cache for s in states], width)
            key_mask = torch.arange(width)[None, :] >= (width - lengths)[:, None]
        sizes = torch.tensor([len(t) for t in tails])
        if int(sizes.min()) < 1:
            raise ValueError("every tail needs a token (the last one is read)")
        span = int(sizes.max())
        ids = torch.full((len(tails), span), self.tok.pad_id, dtype=torch.long)
        for i, t in enumerate(tails):
            ids[i, span - len(t) :] = torch.tensor(t)
        columns = torch.arange(span)[None, :] - (span - sizes)[:, None]
        key_mask = torch.cat([key_mask, columns >= 0], dim=1)
        positions = lengths[:, None] + columns.clamp(min=0)
        out = self.backbone.forward_planner(
            ids, cache, positions=positions, key_mask=key_mask, last_only=not every_position
        )
        logits = out.logits.float() if every_position else out.logits[:, -1].float()
        logp = torch.log_softmax(logits, dim=-1)
        return ExtendedRows(logp, out.values[:, -1], out.cache, key_mask, lengths + sizes)

    def _prompt_states(self, prompts: list[list[int]]) -> list[PromptState]:
        """Each prompt's kept state (cache, next-token log-probabilities, V); the new ones
        are computed together, in batches of `value_batch_size`, on top of their base (the
        instruction and s0, shared by every prompt of a search: `_base_length`)."""
        keys = [tuple(p) for p in prompts]
        found: dict[tuple[int, ...], PromptState] = {}
        for key in keys:
            if key in self._prompts:
                self._prompts.move_to_end(key)
                found[key] = self._prompts[key]
        missing = [k for k in dict.fromkeys(keys) if k not in found]
        for start in range(0, len(missing), self.value_batch_size):
            chunk = missing[start : start + self.value_batch_size]
            cuts = [self._base_length(k) for k in chunk]
            if all(0 < cut < len(k) for cut, k in zip(cuts, chunk, strict=True)):
                bases = self._prompt_states(
                    [list(k[:cut]) for k, cut in zip(chunk, cuts, strict=True)]
                )
                tails = [list(k[cut:]) for k, cut in zip(chunk, cuts, strict=True)]
            else:
                bases, tails = None, [list(k) for k in chunk]
            run = self._extend(bases, tails)
            rows = self.backbone.cache_rows(run.cache, run.key_mask)
            for i, k in enumerate(chunk):
                found[k] = PromptState(rows[i], run.logp[i], float(run.values[i]), len(k))
                self._prompts[k] = found[k]
        while len(self._prompts) > self.prompt_cache_size:
            self._prompts.popitem(last=False)
        return [found[k] for k in keys]

    def _base_length(self, prompt: tuple[int, ...]) -> int:
        """Where a node query's base ends: after the <sep> that closes s0 (sequences.py);
        0 if it has none."""
        seps = [i for i, t in enumerate(prompt[:-1]) if t == self.tok.sep_id][:2]
        return seps[1] + 1 if len(seps) == 2 else 0

    def _distinct(self, finished: list[tuple[float, list[int]]], width: int) -> list[EdgeProposal]:
        """Token sequences that decode to the same edge (up to spacing) are one edge: their
        mass adds up."""
        mass: dict[str, float] = {}
        for score, ids in finished:
            text = canonical_edge(self.tok.decode(ids))
            mass[text] = mass.get(text, 0.0) + math.exp(score)
        ranked = sorted(mass.items(), key=lambda kv: (-kv[1], kv[0]))
        return [EdgeProposal(text, p) for text, p in ranked[:width]]

    @torch.inference_mode()
    def predict_nodes(self, items: Sequence[tuple[PlanContext, str, str]]) -> list[str]:
        """Every child of the batch decoded together (left-padded prompts, greedy), each as a
        scene delta that is then applied to its parent (scene_delta.py). A child's prompt is
        its parent's node query (kept from the proposals) and the edge."""
        out: list[str] = []
        for start in range(0, len(items), self.value_batch_size):
            chunk = items[start : start + self.value_batch_size]
            aliases = [self.aliases(c, n) for c, n, _ in chunk]
            hidden = [
                (a.hide_context(c), a.hide_scene(n), a.hide(e))
                for a, (c, n, e) in zip(aliases, chunk, strict=True)
            ]
            prompts = [node_query(self.tok, c, n, self.limit) for c, n, _ in hidden]
            children = [child_query(self.tok, c, n, e, self.limit) for c, n, e in hidden]
            deltas = self._greedy_batch(
                prompts, [c[len(p) :] for p, c in zip(prompts, children, strict=True)]
            )
            out += [
                a.restore_scene(apply_delta(node, d))
                for a, (_, node, _), d in zip(aliases, hidden, deltas, strict=True)
            ]
        return out

    def _greedy_batch(self, prompts: list[list[int]], edges: list[list[int]]) -> list[str]:
        """Greedy decoding of every row at once. With a drafter each forward also checks a
        draft of the tokens that follow (drafter.py): a row keeps the drafted tokens its
        own argmax agrees with, then takes its argmax at the first disagreement, so a
        forward settles one token or more and the text is plain greedy decoding's. Rejected
        draft positions stay in the cache, masked."""
        longest = max(len(p) + len(e) for p, e in zip(prompts, edges, strict=True))
        budget = min(self.max_node_tokens, self.limit - longest)
        run = self._extend(self._prompt_states(prompts), edges)
        cache, key_mask, position = run.cache, run.key_mask, run.next_position
        rows = len(prompts)
        recent = [(p + e)[-self.draft_context :] for p, e in zip(prompts, edges, strict=True)]
        decoded: list[list[int]] = [[] for _ in range(rows)]
        done = [budget < 1] * rows
        pending = self._choose(run.logp[:, None])[:, 0].tolist()
        while True:
            for i in range(rows):  # the token each row's last forward chose
                if not done[i]:
                    done[i] = self._take(decoded[i], pending[i], budget)
                    done[i] = done[i] or int(position[i]) >= self.limit
            if all(done):
                break
            drafts = [
                []
                if done[i] or self.drafter is None
                else self.drafter.draft(
                    [*recent[i], *decoded[i][-self.draft_context :]],
                    min(
                        self.draft_tokens,
                        budget - len(decoded[i]),
                        self.limit - int(position[i]) - 1,
                    ),
                )
                for i in range(rows)
            ]
            span = 1 + max(len(d) for d in drafts)
            ids = torch.full((rows, span), self.tok.pad_id, dtype=torch.long)
            for i, d in enumerate(drafts):
                ids[i, : 1 + len(d)] = torch.tensor([pending[i], *d])
            columns = torch.arange(span)
            sent = columns[None, :] <= torch.tensor([len(d) for d in drafts])[:, None]
            positions = (position[:, None] + columns[None, :]).clamp(max=self.limit - 1)
            out = self.backbone.forward_planner(
                ids,
                cache,
                positions=positions,
                key_mask=torch.cat([key_mask, sent], 1),
                with_values=False,
            )
            cache = out.cache
            chosen = self._choose(out.logits.float()).tolist()
            agreed = []
            for i, d in enumerate(drafts):
                n = 0
                while n < len(d) and d[n] == chosen[i][n] and not done[i]:
                    done[i] = self._take(decoded[i], d[n], budget)
                    n += 1
                agreed.append(n)
                pending[i] = chosen[i][n]
            kept = columns[None, :] <= torch.tensor(agreed)[:, None]
            key_mask = torch.cat([key_mask, sent & kept], 1)
            position = position + 1 + torch.tensor(agreed)
        return [self.tok.decode(d) for d in decoded]

    def _choose(self, logp: torch.Tensor) -> torch.Tensor:
        """Greedy tokens (rows, positions) of the world model: never padding or <bos>."""
        logp[..., [self.tok.pad_id, self.tok.bos_id]] = -torch.inf
        return logp.argmax(dim=-1)

    def _take(self, decoded: list[int], token: int, budget: int) -> bool:
        """Append a chosen token to a row's delta; True when the row is finished (a special
        token ends it, unwritten; or the budget is spent)."""
        if token in self.stop_ids:
            return True
        decoded.append(token)
        return len(decoded) >= budget

    @torch.inference_mode()
    def values(self, items: Sequence[tuple[PlanContext, str]]) -> list[float]:
        aliases = [self.aliases(ctx, node) for ctx, node in items]
        queries = [
            node_query(self.tok, a.hide_context(ctx), a.hide_scene(node), self.limit)
            for a, (ctx, node) in zip(aliases, items, strict=True)
        ]
        return [state.value for state in self._prompt_states(queries)] if queries else []
