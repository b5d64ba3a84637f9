"""OpenAI's streaming format: server-sent events, one `data: <json chunk>` per delta and a
final `data: [DONE]`, for completions (`text_completion` chunks) and chat
(`chat.completion.chunk`, the first delta of each choice carrying the role)."""

from __future__ import annotations

import json
import time
import uuid
from collections.abc import AsyncIterator
from typing import Any

from starlette.responses import StreamingResponse
from starlette.types import Receive, Scope, Send

from services.llm.generation_call import StreamingGeneration, TextDelta

DONE = b"data: [DONE]\n\n"


def _event(chunk: dict[str, Any]) -> bytes:
    return b"data: " + json.dumps(chunk, separators=(",", ":")).encode() + b"\n\n"


async def completion_events(
    deltas: AsyncIterator[TextDelta], model: str, n: int
) -> AsyncIterator[bytes]:
    head = {"id": f"cmpl-{uuid.uuid4().hex}", "object": "text_completion"}
    async for delta in deltas:
        choice = {
            "index": delta.prompt_index * n + delta.sample_index,
            "text": delta.text,
            "logprobs": None,
            "finish_reason": delta.finish_reason,
        }
        yield _event({**head, "created": int(time.time()), "model": model, "choices": [choice]})
    yield DONE


async def chat_events(deltas: AsyncIterator[TextDelta], model: str) -> AsyncIterator[bytes]:
    head = {"id": f"chatcmpl-{uuid.uuid4().hex}", "object": "chat.completion.chunk"}
    started: set[int] = set()
    async for delta in deltas:
        index = delta.sample_index
        message: dict[str, str] = {}
        if index not in started:
            started.add(index)
            message["role"] = "assistant"
        if delta.text or delta.finish_reason is None:
            message["content"] = delta.text
        choice = {"index": index, "delta": message, "finish_reason": delta.finish_reason}
        yield _event({**head, "created": int(time.time()), "model": model, "choices": [choice]})
    yield DONE


class GenerationResponse(StreamingResponse):
    """Server-sent events of a streaming generation, which it closes when the response ends
    for whatever reason: a finished stream, or a client that hung up midway (Starlette then
    stops sending; the decode loop must stop too)."""

    def __init__(self, events: AsyncIterator[bytes], generation: StreamingGeneration) -> None:
        super().__init__(events, media_type="text/event-stream")
        self.generation = generation

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        try:
            await super().__call__(scope, receive, send)
        finally:
            await self.generation.close()
