"""Turn generation results into OpenAI response bodies (domain -> wire)."""

from __future__ import annotations

import time
import uuid

from services.llm.engine.generator import GenerationResult, Sample, TextGenerator
from shared.models.llm import (
    ChatChoice,
    ChatCompletionResponse,
    ChatMessage,
    ChoiceLogprobs,
    CompletionChoice,
    CompletionLogprobs,
    CompletionResponse,
    TokenLogprob,
    TopLogprob,
    Usage,
)


def _usage(result: GenerationResult) -> Usage:
    return Usage(
        prompt_tokens=result.prompt_tokens,
        completion_tokens=result.completion_tokens,
        total_tokens=result.prompt_tokens + result.completion_tokens,
    )


def _completion_logprobs(sample: Sample, gen: TextGenerator) -> CompletionLogprobs:
    tokens = [gen.decode([t]) for t in sample.token_ids]
    offsets = [len(gen.decode(sample.token_ids[:i])) for i in range(len(sample.token_ids))]
    top = [{gen.decode([t]): lp for t, lp in alts.items()} for alts in sample.top_logprobs]
    return CompletionLogprobs(
        tokens=tokens, token_logprobs=sample.token_logprobs, top_logprobs=top, text_offset=offsets
    )


def completion_response(
    result: GenerationResult, gen: TextGenerator, model: str, n: int, with_logprobs: bool
) -> CompletionResponse:
    choices = [
        CompletionChoice(
            index=s.prompt_index * n + s.sample_index,
            text=s.text or "",
            finish_reason="stop" if s.finish_reason == "stop" else "length",
            logprobs=_completion_logprobs(s, gen) if with_logprobs else None,
        )
        for s in result.samples
    ]
    return CompletionResponse(
        id=f"cmpl-{uuid.uuid4().hex}",
        created=int(time.time()),
        model=model,
        choices=choices,
        usage=_usage(result),
    )


def _chat_logprobs(sample: Sample, gen: TextGenerator) -> ChoiceLogprobs:
    content = [
        TokenLogprob(
            token=gen.decode([t]),
            logprob=lp,
            top_logprobs=[
                TopLogprob(token=gen.decode([a]), logprob=alp) for a, alp in alts.items()
            ],
        )
        for t, lp, alts in zip(
            sample.token_ids, sample.token_logprobs, sample.top_logprobs, strict=True
        )
    ]
    return ChoiceLogprobs(content=content)


def chat_response(
    result: GenerationResult, gen: TextGenerator, model: str, with_logprobs: bool
) -> ChatCompletionResponse:
    choices = [
        ChatChoice(
            index=s.sample_index,
            message=ChatMessage(role="assistant", content=s.text or ""),
            finish_reason="stop" if s.finish_reason == "stop" else "length",
            logprobs=_chat_logprobs(s, gen) if with_logprobs else None,
        )
        for s in result.samples
    ]
    return ChatCompletionResponse(
        id=f"chatcmpl-{uuid.uuid4().hex}",
        created=int(time.time()),
        model=model,
        choices=choices,
        usage=_usage(result),
    )
