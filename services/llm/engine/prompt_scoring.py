"""Log-probabilities of prompt tokens (OpenAI's `echo` with `logprobs`), the legacy way of
scoring candidate continuations: send `prefix + candidate` for each candidate and sum the
logprobs of the tokens past the prefix.

A request's prompts share a long beginning (a system prompt, a context) and differ in a
short candidate. Their longest common token prefix is prefilled once, or taken from
`ScoredPrefixCache` when an earlier request began the same way, and every suffix then runs
in one batched forward over that prefix's KV expanded to the batch. Suffixes are
right-padded and need no attention mask: under the causal mask a real token never attends
to a later position, so the pads after it change nothing that is read. The results equal a
plain forward of each prompt alone (a test checks 1e-4 in float32). Scoring takes the
generator's lock, so it never runs beside a generation.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import torch
from transformers import DynamicCache

from services.llm.engine.generation import GenerationCancelled, PromptScore
from services.llm.engine.generator import TextGenerator
from services.llm.engine.prefix_cache import Layers, common_prefix
from services.llm.engine.scored_prefixes import MAX_TOP, ScoredPrefix, ScoredPrefixCache

__all__ = ["PromptScore", "PromptScorer"]  # PromptScore re-exported for its callers


@dataclass
class _Forward:
    """Per position of a forward: the logprob of the token that follows it, the top
    alternatives there, and the whole distribution after each row's last position."""

    layers: Layers
    next_logprobs: torch.Tensor  # (B, S)
    top_values: torch.Tensor  # (B, S, k)
    top_ids: torch.Tensor  # (B, S, k)
    last: torch.Tensor  # (B, vocab): after the last position of the batch


class PromptScorer:
    def __init__(
        self, generator: TextGenerator, *, prefix_entries: int = 8, tokens_per_forward: int = 512
    ) -> None:
        self.generator = generator
        self.prefixes = ScoredPrefixCache(prefix_entries)
        # Bounds one forward's logits (tokens x 49k vocabulary floats): longer inputs are
        # run in chunks of positions over the growing KV cache, with the same results.
        self.tokens_per_forward = tokens_per_forward

    def score(
        self,
        encoded: Sequence[list[int]],
        top_logprobs: int = 0,
        cancel: threading.Event | None = None,
    ) -> list[PromptScore]:
        """Every token's logprob in each prompt (token ids, each at least one token)."""
        cancel = cancel or threading.Event()
        if cancel.is_set():
            raise GenerationCancelled
        # Every prompt keeps at least one token past the prefix: the batch reads its rows.
        shared = min(len(ids) for ids in encoded) - 1
        for ids in encoded[1:]:
            shared = min(shared, common_prefix(encoded[0], ids))
        with self.generator.lock, torch.inference_mode():
            prefix = self._prefix(encoded[0][:shared], cancel) if shared > 0 else None
            suffixes = self._suffixes(encoded, prefix, top_logprobs, cancel)
        return [_join(ids, prefix, suffixes, row, top_logprobs) for row, ids in enumerate(encoded)]

    def _prefix(self, ids: list[int], cancel: threading.Event) -> ScoredPrefix:
        hit = self.prefixes.lookup(ids)
        if hit is not None and hit.reused == len(ids):  # the very same prefix
            return hit.entry
        reused = hit.reused if hit is not None else 0
        if hit is not None:
            known = hit.entry.known(ids, reused + 1)
            past = [(k[..., :reused, :], v[..., :reused, :]) for k, v in hit.entry.layers]
        else:
            nan = torch.tensor([float("nan")])
            known = (nan, torch.zeros((1, MAX_TOP)), torch.zeros((1, MAX_TOP), dtype=torch.long))
            past = None
        tokens = torch.tensor([ids[reused:]])
        targets = torch.tensor([[*ids[reused + 1 :], 0]])  # the last one's is not read
        run = self._forward(tokens, targets, past, reused, MAX_TOP, cancel)
        entry = ScoredPrefix(
            ids=tuple(ids),
            layers=run.layers,
            logprobs=torch.cat([known[0], run.next_logprobs[0, :-1]]),
            top_values=torch.cat([known[1], run.top_values[0, :-1]]),
            top_ids=torch.cat([known[2], run.top_ids[0, :-1]]),
            next_logprobs=run.last[0],
        )
        self.prefixes.store(entry)
        return entry

    def _suffixes(
        self,
        encoded: Sequence[list[int]],
        prefix: ScoredPrefix | None,
        top_k: int,
        cancel: threading.Event,
    ) -> _Forward:
        start = len(prefix.ids) if prefix is not None else 0
        rows = [ids[start:] for ids in encoded]
        width = max(len(r) for r in rows)
        tokens = torch.full((len(rows), width), self.generator.pad_id, dtype=torch.long)
        targets = torch.zeros((len(rows), width), dtype=torch.long)
        for r, row in enumerate(rows):  # right padding: the pads come after every real token
            tokens[r, : len(row)] = torch.tensor(row)
            targets[r, : len(row) - 1] = torch.tensor(row[1:])
        past = prefix.layers if prefix is not None else None
        return self._forward(tokens, targets, past, start, top_k, cancel)

    def _forward(
        self,
        tokens: torch.Tensor,
        targets: torch.Tensor,
        past: Layers | None,
        start: int,
        top_k: int,
        cancel: threading.Event,
    ) -> _Forward:
        rows, width = tokens.shape
        expanded = [(k.expand(rows, -1, -1, -1), v.expand(rows, -1, -1, -1)) for k, v in past or []]
        cache: Any = DynamicCache(ddp_cache_data=expanded) if expanded else DynamicCache()
        step = max(1, self.tokens_per_forward // rows)
        chosen, values, ids = [], [], []
        for begin in range(0, width, step):
            if cancel.is_set():
                raise GenerationCancelled
            chunk = tokens[:, begin : begin + step]
            positions = torch.arange(start + begin, start + begin + chunk.shape[1])
            out = self.generator.model(
                input_ids=chunk,
                position_ids=positions.expand(rows, -1),
                cache=cache,
                use_cache=True,
            )
            cache = out.cache
            logprobs = torch.log_softmax(out.logits.float(), dim=-1)
            target = targets[:, begin : begin + step, None]
            chosen.append(logprobs.gather(-1, target).squeeze(-1))
            top = logprobs.topk(top_k, dim=-1) if top_k else None
            values.append(top.values if top else logprobs.new_zeros((*chunk.shape, 0)))
            ids.append(top.indices if top else target.new_zeros((*chunk.shape, 0)))
        layers = [(layer.keys, layer.values) for layer in cache.layers]
        return _Forward(
            layers,
            torch.cat(chosen, 1),
            torch.cat(values, 1),
            torch.cat(ids, 1),
            logprobs[:, -1].clone(),  # not a view: a cached prefix must not pin the chunk
        )


def _join(
    ids: list[int], prefix: ScoredPrefix | None, suffixes: _Forward, row: int, top_k: int
) -> PromptScore:
    """One prompt's scores: the prefix's tokens (after the first), the token right after
    the prefix (from the distribution the prefix ends with), then the suffix's own."""
    start = len(prefix.ids) if prefix is not None else 0
    logprobs: list[float | None] = [None]
    tops: list[dict[int, float] | None] = [None]
    parts: list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]] = []
    if prefix is not None:
        after = prefix.next_logprobs
        alternatives = after.topk(top_k)
        parts.append(
            (prefix.logprobs[1:], prefix.top_values[1:, :top_k], prefix.top_ids[1:, :top_k])
        )
        parts.append(
            (after[ids[start]][None], alternatives.values[None], alternatives.indices[None])
        )
    read = len(ids) - start - 1  # the suffix's positions that predict one of its tokens
    parts.append(
        (
            suffixes.next_logprobs[row, :read],
            suffixes.top_values[row, :read],
            suffixes.top_ids[row, :read],
        )
    )
    for chosen, values, indices in parts:
        logprobs.extend(chosen.tolist())
        tops.extend(
            dict(zip(i, v, strict=True))
            for i, v in zip(indices.tolist(), values.tolist(), strict=True)
        )
    return PromptScore(token_ids=list(ids), token_logprobs=logprobs, top_logprobs=tops)
