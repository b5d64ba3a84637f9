"""Turn generation results into OpenAI response bodies (domain -> wire)."""

from __future__ import annotations

import time
import uuid
from dataclasses import dataclass
from itertools import accumulate

from services.llm.engine.generation import GenerationResult, PromptScore, Sample
from services.llm.engine.text_engine import TextEngine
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


@dataclass(frozen=True)
class Echo:
    """The prompts a completion repeats (`echo`): as text, and scored with `logprobs`."""

    texts: list[str]
    scores: list[PromptScore] | None = None


def echoed_prompts(
    prompts: list[str | list[int]], gen: TextEngine, scores: list[PromptScore] | None
) -> Echo:
    texts = [p if isinstance(p, str) else gen.decode(p) for p in prompts]
    return Echo(texts, scores)


def _tokens_and_offsets(ids: list[int], gen: TextEngine) -> tuple[list[str], list[int]]:
    """Each token's text and its character offset in the decoded whole: the tokens' lengths
    summed where they add up to that text (as for most text), else the decoded prefix before
    each token (a character split over two tokens decodes otherwise on its own)."""
    tokens = [str(t) for t in gen.tokenizer.batch_decode([[t] for t in ids])]
    if "".join(tokens) == gen.decode(ids):
        return tokens, list(accumulate((len(t) for t in tokens), initial=0))[:-1]
    return tokens, [len(gen.decode(ids[:i])) for i in range(len(ids))]


def _completion_logprobs(
    sample: Sample, gen: TextEngine, prompt: PromptScore | None, shift: int
) -> CompletionLogprobs:
    """The sample's tokens, after the prompt's when it is echoed (`shift`: its length)."""
    tokens, offsets = _tokens_and_offsets(sample.token_ids, gen)
    top: list[dict[str, float] | None] = [
        {gen.decode([t]): lp for t, lp in alts.items()} for alts in sample.top_logprobs
    ]
    logprobs: list[float | None] = list(sample.token_logprobs)
    offsets = [shift + o for o in offsets]
    if prompt is not None:
        prompt_tokens, prompt_offsets = _tokens_and_offsets(prompt.token_ids, gen)
        tokens, offsets = prompt_tokens + tokens, prompt_offsets + offsets
        logprobs = prompt.token_logprobs + logprobs
        top = [
            None if alts is None else {gen.decode([t]): lp for t, lp in alts.items()}
            for alts in prompt.top_logprobs
        ] + top
    return CompletionLogprobs(
        tokens=tokens, token_logprobs=logprobs, top_logprobs=top, text_offset=offsets
    )


def _completion_choice(
    sample: Sample, gen: TextEngine, n: int, with_logprobs: bool, echo: Echo | None
) -> CompletionChoice:
    prompt = echo.texts[sample.prompt_index] if echo is not None else ""
    score = echo.scores[sample.prompt_index] if echo is not None and echo.scores else None
    return CompletionChoice(
        index=sample.prompt_index * n + sample.sample_index,
        text=prompt + (sample.text or ""),
        finish_reason="stop" if sample.finish_reason == "stop" else "length",
        logprobs=_completion_logprobs(sample, gen, score, len(prompt)) if with_logprobs else None,
    )


def completion_response(
    result: GenerationResult,
    gen: TextEngine,
    model: str,
    n: int,
    with_logprobs: bool,
    echo: Echo | None = None,
) -> CompletionResponse:
    choices = [_completion_choice(s, gen, n, with_logprobs, echo) for s in result.samples]
    return CompletionResponse(
        id=f"cmpl-{uuid.uuid4().hex}",
        created=int(time.time()),
        model=model,
        choices=choices,
        usage=_usage(result),
    )


def _chat_logprobs(sample: Sample, gen: TextEngine) -> ChoiceLogprobs:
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
    result: GenerationResult, gen: TextEngine, model: str, with_logprobs: bool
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
