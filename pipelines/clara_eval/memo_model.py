"""A memoising wrapper of the language-model port, for the evaluation only: CLARA with and
without grounding share their samples, so the second pass costs only the calls that differ.
Exact keys (prompts and every sampling argument); outputs are deterministic given the seed."""

from __future__ import annotations

import json

import numpy as np

from services.clara.engine.language_model import Completion, LanguageModel


class MemoModel:
    def __init__(self, model: LanguageModel) -> None:
        self.model = model
        self.completions: dict[str, list[Completion]] = {}
        self.embeddings: dict[str, np.ndarray] = {}
        self.calls = 0
        self.hits = 0

    async def complete(
        self,
        prompts: list[str],
        *,
        max_tokens: int,
        temperature: float,
        stop: list[str],
        seed: int | None = None,
        logprobs: int | None = None,
    ) -> list[Completion]:
        key = json.dumps([prompts, max_tokens, temperature, stop, seed, logprobs])
        self.calls += 1
        if key in self.completions:
            self.hits += 1
            return self.completions[key]
        result = await self.model.complete(
            prompts,
            max_tokens=max_tokens,
            temperature=temperature,
            stop=stop,
            seed=seed,
            logprobs=logprobs,
        )
        self.completions[key] = result
        return result

    async def embed(self, texts: list[str]) -> np.ndarray:
        missing = [t for t in dict.fromkeys(texts) if t not in self.embeddings]
        if missing:
            for text, vector in zip(missing, await self.model.embed(missing), strict=True):
                self.embeddings[text] = vector
        return np.stack([self.embeddings[t] for t in texts])

    def forget_completions(self) -> None:
        """Per command: the completion cache only serves the passes over one command."""
        self.completions.clear()
