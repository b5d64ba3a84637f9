"""Checks of a request against this server's limits and models, answered as 422/404 naming
the field: pydantic bounds describe the API, these describe this deployment."""

from __future__ import annotations

from typing import Any

from services.llm.engine.runtime import CompletionModel, LLMRuntime
from shared.models.llm import CompletionRequest, SamplingParams
from shared.problem import ProblemError
from shared.settings.llm import LLMServerSettings


def completion_model(
    runtime: LLMRuntime, requested: str | None, field: str = "body.model"
) -> CompletionModel:
    """The served completion model a request names (the base without one); 404 else."""
    if not requested:
        return runtime.default
    if requested not in runtime.completions:
        served = ", ".join(runtime.completions)
        raise ProblemError.invalid_field(
            field, f"unknown model {requested!r}; served: {served}", status=404
        )
    return runtime.completions[requested]


def check_model(requested: str | None, served: str, field: str = "body.model") -> str:
    if requested and requested != served:
        raise ProblemError.invalid_field(
            field, f"unknown model {requested!r}; served: {served}", status=404
        )
    return served


def check_sampling(
    params: SamplingParams, settings: LLMServerSettings, max_tokens: int, prompts: int = 1
) -> None:
    if max_tokens > settings.max_tokens_cap:
        raise ProblemError.invalid_field(
            "body.max_tokens", f"at most {settings.max_tokens_cap} on this server"
        )
    if params.n > settings.max_n:
        raise ProblemError.invalid_field("body.n", f"at most {settings.max_n} on this server")
    if params.n * prompts > settings.max_n * 4:
        raise ProblemError.invalid_field(
            "body.prompt", f"prompts x n may be at most {settings.max_n * 4} on this server"
        )


SSE_RESPONSE: dict[int | str, dict[str, Any]] = {
    200: {
        "content": {"text/event-stream": {}},
        "description": "With `stream`: the samples as server-sent events, then `data: [DONE]`.",
    }
}


def check_streamable(with_logprobs: bool) -> None:
    if with_logprobs:
        raise ProblemError.invalid_field(
            "body.stream", "a stream carries no logprobs; ask without stream for them"
        )


def check_echo(body: CompletionRequest) -> None:
    """`max_tokens: 0` asks for the prompt alone, which only `echo` returns; an echoed
    prompt's logprobs are not streamed either."""
    if body.max_tokens == 0 and not body.echo:
        raise ProblemError.invalid_field(
            "body.max_tokens", "0 only with echo (the prompt alone is returned)"
        )
    if body.echo and body.stream:
        raise ProblemError.invalid_field(
            "body.stream", "an echoed prompt is not streamed; ask without stream"
        )
