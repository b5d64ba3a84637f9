"""The infuser's `ChoiceModel` over any OpenAI-compatible server (the embedded one, vLLM, ...).

A label is scored the legacy-completions way: the prefix with the label appended, `echo`
with `logprobs` and `max_tokens: 0`, and the mean logprob of the tokens that reach past the
prefix. A server that refuses `echo` (OpenAI's newer models, some proxies) is remembered as
one without logprobs, and the infuser reads text instead. Transient failures (unreachable,
5xx, 429) are retried with backoff before `ModelUnreachable` reaches the infuser."""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Awaitable, Callable, Sequence
from typing import TypeVar

from services.persona.engine.infuser import ModelUnreachable
from shared.clients.base import ServiceError, ServiceUnreachable
from shared.clients.llm import LLMClient
from shared.models.llm import CompletionLogprobs, CompletionRequest, CompletionResponse

log = logging.getLogger(__name__)
T = TypeVar("T")
RETRYABLE_STATUSES = {429, 500, 502, 503, 504}


def label_logprob(logprobs: CompletionLogprobs | None, prefix_chars: int) -> float | None:
    """Mean logprob of the echoed tokens that end past the prefix."""
    if logprobs is None:
        return None
    values = [
        lp
        for token, lp, offset in zip(
            logprobs.tokens, logprobs.token_logprobs, logprobs.text_offset, strict=False
        )
        if offset + len(token) > prefix_chars and lp is not None
    ]
    return sum(values) / len(values) if values else None


class LLMChoiceModel:
    def __init__(
        self,
        client: LLMClient,
        model: str | None,
        *,
        attempts: int = 4,
        backoff_s: float = 1.0,
    ) -> None:
        self.client = client
        self.model = model
        self.attempts = attempts
        self.backoff_s = backoff_s
        self.echo_supported = True

    async def _retried(self, call: Callable[[], Awaitable[T]], what: str) -> T:
        for attempt in range(self.attempts):
            try:
                return await call()
            except ServiceUnreachable as exc:
                problem = f"the LLM is {exc.state} ({exc.cause})"
            except ServiceError as exc:
                if exc.status not in RETRYABLE_STATUSES:
                    raise
                problem = f"the LLM answered {exc.status}"
            if attempt + 1 < self.attempts:
                log.warning("retrying %s: %s", what, problem)
                await asyncio.sleep(self.backoff_s * 2**attempt)
        raise ModelUnreachable(f"{problem}, {self.attempts} attempts")

    async def label_scores(self, prefix: str, labels: Sequence[str]) -> list[float] | None:
        if not self.echo_supported:
            return None
        request = CompletionRequest(
            model=self.model,
            prompt=[prefix + label for label in labels],
            echo=True,
            logprobs=0,
            max_tokens=0,
            temperature=0.0,
        )
        try:
            response: CompletionResponse = await self._retried(
                lambda: self.client.complete(request), "label scoring"
            )
        except ServiceError as exc:  # 4xx: this server does not score prompts
            log.warning("the LLM refused echo scoring (%s); reading text instead", exc.status)
            self.echo_supported = False
            return None
        scores = [label_logprob(c.logprobs, len(prefix)) for c in response.choices]
        if len(scores) != len(labels) or any(s is None for s in scores):
            self.echo_supported = False  # answered, but without usable prompt logprobs
            return None
        return [float(s) for s in scores if s is not None]

    async def complete(self, prompt: str, max_tokens: int, seed: int) -> str:
        request = CompletionRequest(
            model=self.model,
            prompt=prompt,
            max_tokens=max_tokens,
            temperature=0.0 if seed == 0 else 0.7,
            seed=seed,
        )
        response: CompletionResponse = await self._retried(
            lambda: self.client.complete(request), "completion"
        )
        return response.choices[0].text if response.choices else ""
