"""`POST /v1/chat/completions`: the model's chat template, then batched sampling."""

from __future__ import annotations

from fastapi import APIRouter, Request

from services.llm.dependencies import RuntimeDep, SettingsDep
from services.llm.engine.generation import GenerationParams
from services.llm.engine.text_engine import NoChatTemplate, chat_prompt
from services.llm.event_stream import GenerationResponse, chat_events
from services.llm.generation_call import StreamingGeneration, check_prompts, generate
from services.llm.openai_mapping import chat_response
from services.llm.request_checks import (
    SSE_RESPONSE,
    check_sampling,
    check_streamable,
    completion_model,
)
from shared.models.llm import ChatCompletionRequest, ChatCompletionResponse
from shared.problem import ProblemError

router = APIRouter(prefix="/v1", tags=["chat"])


@router.post(
    "/chat/completions",
    response_model=ChatCompletionResponse,
    summary="Reply to a conversation",
    responses=SSE_RESPONSE,
)
async def create(
    body: ChatCompletionRequest, settings: SettingsDep, runtime: RuntimeDep, request: Request
) -> ChatCompletionResponse | GenerationResponse:
    served = completion_model(runtime, body.model)
    model = served.name
    max_tokens = body.max_completion_tokens or body.max_tokens
    check_sampling(body, settings, max_tokens)
    try:
        prompt = chat_prompt(served.generator.tokenizer, [m.model_dump() for m in body.messages])
    except NoChatTemplate as exc:
        raise ProblemError.invalid_field("body.model", f"{model}: {exc}", status=400) from None
    top = (body.top_logprobs or 0) if body.logprobs else None
    params = GenerationParams(
        n=body.n,
        temperature=body.temperature,
        top_p=body.top_p,
        max_tokens=max_tokens,
        stop=tuple(body.stop_list()),
        top_logprobs=top,
        seed=body.seed,
    )
    if body.stream:
        check_streamable(body.logprobs)
        check_prompts(served, [prompt], params, "body.messages")
        generation = StreamingGeneration(served, [prompt], params, request)
        generation.start()
        return GenerationResponse(chat_events(generation.deltas(), model), generation)
    result = await generate(served, [prompt], params, "body.messages", request)
    return chat_response(result, served.generator, model, with_logprobs=body.logprobs)
