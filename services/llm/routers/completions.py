"""`POST /v1/completions`: batched sampling over one or more prompts, and with `echo` the
prompts' own logprobs (candidate scoring, `engine/prompt_scoring.py`)."""

from __future__ import annotations

from fastapi import APIRouter, Request

from services.llm.dependencies import RuntimeDep, SettingsDep
from services.llm.engine.generation import GenerationParams
from services.llm.event_stream import GenerationResponse, completion_events
from services.llm.generation_call import (
    StreamingGeneration,
    check_prompts,
    generate,
    score,
    unsampled,
)
from services.llm.openai_mapping import completion_response, echoed_prompts
from services.llm.request_checks import (
    SSE_RESPONSE,
    check_echo,
    check_sampling,
    check_streamable,
    completion_model,
)
from shared.models.llm import CompletionRequest, CompletionResponse

router = APIRouter(prefix="/v1", tags=["completions"])


@router.post(
    "/completions",
    response_model=CompletionResponse,
    summary="Complete prompts",
    responses=SSE_RESPONSE,
)
async def create(
    body: CompletionRequest, settings: SettingsDep, runtime: RuntimeDep, request: Request
) -> CompletionResponse | GenerationResponse:
    served = completion_model(runtime, body.model)
    model = served.name
    prompts = body.prompts()
    check_sampling(body, settings, body.max_tokens, prompts=len(prompts))
    check_echo(body)
    params = GenerationParams(
        n=body.n,
        temperature=body.temperature,
        top_p=body.top_p,
        max_tokens=body.max_tokens,
        stop=tuple(body.stop_list()),
        top_logprobs=body.logprobs,
        seed=body.seed,
    )
    if body.stream:
        check_streamable(body.logprobs is not None)
        check_prompts(served, prompts, params, "body.prompt")
        generation = StreamingGeneration(served, prompts, params, request)
        generation.start()
        return GenerationResponse(completion_events(generation.deltas(), model, body.n), generation)
    echo = None
    if body.echo:
        encoded = check_prompts(served, prompts, params, "body.prompt")
        scores = None
        if body.logprobs is not None:
            scores = await score(served, encoded, body.logprobs, request)
        echo = echoed_prompts(prompts, served.generator, scores)
    if body.max_tokens > 0:
        result = await generate(served, prompts, params, "body.prompt", request)
    else:  # max_tokens 0 comes with echo only (check_echo): the prompts alone
        result = unsampled(encoded, body.n)
    return completion_response(
        result, served.generator, model, body.n, body.logprobs is not None, echo
    )
