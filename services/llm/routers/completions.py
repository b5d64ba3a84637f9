"""`POST /v1/completions`: batched sampling over one or more prompts."""

from __future__ import annotations

from fastapi import APIRouter, Request

from services.llm.dependencies import RuntimeDep, SettingsDep
from services.llm.engine.generator import GenerationParams
from services.llm.generation_call import generate
from services.llm.openai_mapping import completion_response
from services.llm.request_checks import check_model, check_sampling
from shared.models.llm import CompletionRequest, CompletionResponse

router = APIRouter(prefix="/v1", tags=["completions"])


@router.post("/completions", response_model=CompletionResponse, summary="Complete prompts")
async def create(
    body: CompletionRequest, settings: SettingsDep, runtime: RuntimeDep, request: Request
) -> CompletionResponse:
    model = check_model(body.model, settings.model_name)
    prompts = body.prompts()
    check_sampling(body, settings, body.max_tokens, prompts=len(prompts))
    params = GenerationParams(
        n=body.n,
        temperature=body.temperature,
        top_p=body.top_p,
        max_tokens=body.max_tokens,
        stop=tuple(body.stop_list()),
        top_logprobs=body.logprobs,
        seed=body.seed,
    )
    result = await generate(runtime, prompts, params, "body.prompt", request)
    return completion_response(
        result, runtime.generator, model, body.n, with_logprobs=body.logprobs is not None
    )
