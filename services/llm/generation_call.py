"""Run a generation off the event loop and turn a too-long prompt into a 422 naming it."""

from __future__ import annotations

import anyio

from services.llm.engine.generator import GenerationParams, GenerationResult, PromptTooLong
from services.llm.engine.runtime import LLMRuntime
from shared.problem import ProblemError


async def generate(
    runtime: LLMRuntime, prompts: list[str], params: GenerationParams, field: str
) -> GenerationResult:
    try:
        return await anyio.to_thread.run_sync(runtime.generator.generate, prompts, params)
    except PromptTooLong as exc:
        where = f"{field}.{exc.index}" if len(prompts) > 1 else field
        raise ProblemError.invalid_field(where, str(exc)) from None
