"""A small service built on the real service template, used as the gateway's upstream in
integration tests: it echoes what it was sent over HTTP and WebSocket and can be told to be
slow, stream, or close a socket with a given code."""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, Query, Request, WebSocket
from fastapi.responses import StreamingResponse

from shared.service_app import create_service_app
from shared.settings.base import ServiceSettings

router = APIRouter(tags=["echo"])


@router.api_route("/echo/{rest:path}", methods=["GET", "POST", "PUT", "DELETE", "PATCH"])
async def echo(request: Request, rest: str) -> dict[str, object]:
    body = await request.body()
    return {
        "method": request.method,
        "path": rest,
        "query": request.url.query,
        "headers": {k: v for k, v in request.headers.items()},
        "body_bytes": len(body),
        "body": body.decode("utf-8", "replace")[:1000],
    }


@router.get("/slow")
async def slow(seconds: float = Query(ge=0, le=30)) -> dict[str, float]:
    await asyncio.sleep(seconds)
    return {"slept": seconds}


@router.get("/events")
async def events(count: int = Query(default=3, ge=1, le=100)) -> StreamingResponse:
    async def stream():  # type: ignore[no-untyped-def]
        for i in range(count):
            yield f"data: {i}\n\n"
            await asyncio.sleep(0.01)

    return StreamingResponse(stream(), media_type="text/event-stream")


@router.websocket("/ws/echo")
async def ws_echo(websocket: WebSocket) -> None:
    await websocket.accept()
    while True:
        message = await websocket.receive()
        if message["type"] == "websocket.disconnect":
            return
        if message.get("bytes") is not None:
            await websocket.send_bytes(message["bytes"])
        else:
            text = message.get("text") or ""
            if text.startswith("close:"):
                _, code, reason = text.split(":", 2)
                await websocket.close(code=int(code), reason=reason)
                return
            await websocket.send_text(text)


@router.websocket("/ws/private")
async def ws_private(websocket: WebSocket) -> None:
    await websocket.close(code=1008, reason="not for you")


def create_app() -> object:
    return create_service_app(
        name="echo",
        title="echo",
        description="Test upstream.",
        settings=ServiceSettings(),
        routers=[router],
    )
