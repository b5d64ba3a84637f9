"""`POST /v1/completions` and `POST /v1/chat/completions`: batched sampling."""

from __future__ import annotations

import anyio
from fastapi import APIRouter

from services.llm.dependencies import RuntimeDep, SettingsDep
from services.llm.engine.generator import GenerationParams, PromptTooLong, chat_prompt
from services.llm.openai_mapping import chat_response, completion_response
from services.llm.request_checks import check_model, check_sampling
from shared.models.llm import (
    ChatCompletionRequest,
    ChatCompletionResponse,
    CompletionRequest,
    CompletionResponse,
)
from shared.problem import ProblemError

router = APIRouter(prefix="/v1", tags=["completions"])


async def _generate(runtime: RuntimeDep, prompts: list[str], params: GenerationParams,
                    field: str):  # type: ignore[no-untyped-def]
    try:
        return await anyio.to_thread.run_sync(runtime.generator.generate, prompts, params)
    except PromptTooLong as exc:
        where = f"{field}.{exc.index}" if len(prompts) > 1 else field
        raise ProblemError.invalid_field(where, str(exc)) from None


@router.post("/completions", response_model=CompletionResponse, summary="Complete prompts")
async def create(body: CompletionRequest, settings: SettingsDep,
                 runtime: RuntimeDep) -> CompletionResponse:
    model = check_model(body.model, settings.model_name)
    prompts = body.prompts()
    check_sampling(body, settings, body.max_tokens, prompts=len(prompts))
    params = GenerationParams(n=body.n, temperature=body.temperature, top_p=body.top_p,
                              max_tokens=body.max_tokens, stop=tuple(body.stop_list()),
                              top_logprobs=body.logprobs, seed=body.seed)
    result = await _generate(runtime, prompts, params, "body.prompt")
    return completion_response(result, runtime.generator, model, body.n,
                               with_logprobs=body.logprobs is not None)


@router.post("/chat/completions", response_model=ChatCompletionResponse,
             summary="Reply to a conversation")
async def create_chat(body: ChatCompletionRequest, settings: SettingsDep,
                      runtime: RuntimeDep) -> ChatCompletionResponse:
    model = check_model(body.model, settings.model_name)
    max_tokens = body.max_completion_tokens or body.max_tokens
    check_sampling(body, settings, max_tokens)
    prompt = chat_prompt(runtime.generator.tokenizer,
                         [m.model_dump() for m in body.messages])
    top = (body.top_logprobs or 0) if body.logprobs else None
    params = GenerationParams(n=body.n, temperature=body.temperature, top_p=body.top_p,
                              max_tokens=max_tokens, stop=tuple(body.stop_list()),
                              top_logprobs=top, seed=body.seed)
    result = await _generate(runtime, [prompt], params, "body.messages")
    return chat_response(result, runtime.generator, model, with_logprobs=body.logprobs)
