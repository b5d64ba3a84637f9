"""Prompt scoring (`echo` with `logprobs`) on the CTranslate2 engine.

Without alternatives (the persona infuser's `logprobs: 0`) the prompts go to
`score_batch`, which runs them as one padded forward and returns each token's logprob; with
alternatives a prompt's whole log-distribution is read from `forward_batch`, one prompt at
a time (it holds vocabulary x tokens floats: ~200 kB a token). Unlike the transformers
scorer there is no prefix cache: CTranslate2 keeps no state between calls that could be
bounded, so a shared system prompt is prefilled with every request (docs/llm.md, limits).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence

import numpy as np

from services.llm.engine.ct2_generator import Ct2Generator, log_softmax, top_alternatives
from services.llm.engine.generation import GenerationCancelled, PromptScore


class Ct2Scorer:
    def __init__(self, engine: Ct2Generator, *, tokens_per_batch: int = 2048) -> None:
        self.engine = engine
        # Bounds one score_batch forward (tokens x vocabulary logits inside CTranslate2).
        self.tokens_per_batch = tokens_per_batch

    def score(
        self,
        encoded: Sequence[list[int]],
        top_logprobs: int = 0,
        cancel: threading.Event | None = None,
    ) -> list[PromptScore]:
        """Every token's logprob in each prompt (token ids, each at least one token)."""
        cancel = cancel or threading.Event()
        with self.engine.lock:
            if cancel.is_set():
                raise GenerationCancelled
            if top_logprobs == 0:
                return self._chosen(encoded)
            scores = []
            for ids in encoded:
                if cancel.is_set():
                    raise GenerationCancelled
                scores.append(self._with_alternatives(ids, top_logprobs))
            return scores

    def _chosen(self, encoded: Sequence[list[int]]) -> list[PromptScore]:
        results = self.engine.generator.score_batch(
            [self.engine.tokens(ids) for ids in encoded],
            max_batch_size=self.tokens_per_batch,
            batch_type="tokens",
        )
        scores = []
        for ids, result in zip(encoded, results, strict=True):
            logprobs: list[float | None] = [None, *(float(v) for v in result.log_probs)]
            tops: list[dict[int, float] | None] = [None] + [{} for _ in ids[1:]]
            scores.append(PromptScore(list(ids), logprobs[: len(ids)], tops))
        return scores

    def _with_alternatives(self, ids: list[int], top_k: int) -> PromptScore:
        logprobs: list[float | None] = [None]
        tops: list[dict[int, float] | None] = [None]
        if len(ids) > 1:
            out = self.engine.generator.forward_batch([self.engine.tokens(ids)])
            distribution = log_softmax(np.asarray(out)[0])
            for position, token in enumerate(ids[1:]):
                logprobs.append(float(distribution[position, token]))
                tops.append(top_alternatives(distribution[position], top_k))
        return PromptScore(list(ids), logprobs, tops)
