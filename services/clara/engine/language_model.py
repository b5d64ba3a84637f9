"""The language-model port of CLARA's domain core: batched completions (with top logprobs
when asked) and embeddings. The service plugs in the OpenAI-compatible client (any server
behind LLM_BASE_URL); unit tests plug in a scripted model."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from shared.clients.llm import LLMClient
from shared.models.llm import CompletionLogprobs, CompletionRequest, EmbeddingRequest


@dataclass(frozen=True)
class Completion:
    text: str
    first_token_alternatives: dict[str, float] | None = None  # token -> logprob
    token_logprobs: tuple[float, ...] = ()  # of the sampled tokens, when logprobs were asked


class LanguageModel(Protocol):
    async def complete(
        self,
        prompts: list[str],
        *,
        max_tokens: int,
        temperature: float,
        stop: list[str],
        seed: int | None = None,
        logprobs: int | None = None,
    ) -> list[Completion]: ...

    async def embed(self, texts: list[str]) -> np.ndarray: ...


def _first_alternatives(logprobs: CompletionLogprobs | None) -> dict[str, float] | None:
    if logprobs is None or not logprobs.top_logprobs:
        return None
    return logprobs.top_logprobs[0]


class OpenAICompatibleModel:
    """All prompts of a call go in one request (the H context samples are one batch)."""

    def __init__(
        self, client: LLMClient, model: str | None = None, embedding_model: str | None = None
    ) -> None:
        self.client = client
        self.model = model
        self.embedding_model = embedding_model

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
        response = await self.client.complete(
            CompletionRequest(
                model=self.model,
                prompt=prompts,
                n=1,
                max_tokens=max_tokens,
                temperature=temperature,
                stop=stop[:4],
                seed=seed,
                logprobs=logprobs,
            )
        )
        ordered = sorted(response.choices, key=lambda c: c.index)
        return [
            Completion(
                c.text,
                _first_alternatives(c.logprobs),
                tuple(lp for lp in c.logprobs.token_logprobs if lp is not None)
                if c.logprobs
                else (),
            )
            for c in ordered
        ]

    async def embed(self, texts: list[str]) -> np.ndarray:
        response = await self.client.embed(
            EmbeddingRequest(model=self.embedding_model, input=texts)
        )
        vectors = np.array(
            [d.embedding for d in sorted(response.data, key=lambda d: d.index)], dtype=np.float32
        )
        norms = np.linalg.norm(vectors, axis=1, keepdims=True)
        return vectors / np.maximum(norms, 1e-12)  # other servers may not normalise
