"""Run a generation off the event loop, stop it when the caller disconnects, and turn a
too-long prompt into a 422 naming it.

A client that gives up (a timeout, a closed connection) must not keep the model busy: with
one generation at a time, abandoned requests would otherwise queue up in front of live
ones. A watcher waits for the disconnect and sets the generation's cancel flag, which the decode
loop checks at every token and before taking the model lock's turn.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading

import anyio
from starlette.requests import Request

from services.llm.engine.generator import (
    GenerationCancelled,
    GenerationParams,
    GenerationResult,
    PromptTooLong,
)
from services.llm.engine.runtime import LLMRuntime
from shared.disconnect import wait_for_disconnect
from shared.problem import ProblemError


async def _watch(request: Request, cancel: threading.Event) -> None:
    await wait_for_disconnect(request)
    cancel.set()


async def generate(
    runtime: LLMRuntime, prompts: list[str], params: GenerationParams, field: str, request: Request
) -> GenerationResult:
    cancel = threading.Event()
    watcher = asyncio.create_task(_watch(request, cancel))
    try:
        return await anyio.to_thread.run_sync(runtime.generator.generate, prompts, params, cancel)
    except PromptTooLong as exc:
        where = f"{field}.{exc.index}" if len(prompts) > 1 else field
        raise ProblemError.invalid_field(where, str(exc)) from None
    except GenerationCancelled:
        request.app.state.cancelled.inc()
        raise ProblemError(499, "the client closed the request; generation stopped") from None
    finally:
        cancel.set()  # also stops the watcher
        watcher.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await watcher
