"""ASGI middleware of the service template: request ids with access logging, and the body
size limit. Pure ASGI (not BaseHTTPMiddleware) so streaming bodies and WebSockets pass
through untouched and the per-request cost stays in microseconds."""

from __future__ import annotations

import logging
import time

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from shared.problem import problem_response
from shared.request_context import REQUEST_ID_HEADER, accept_request_id, request_id_var

access_log = logging.getLogger("access")


class RequestContextMiddleware:
    """Binds the request id for the whole request and echoes it in the response headers."""

    def __init__(self, app: ASGIApp, *, log_access: bool = True) -> None:
        self.app = app
        self.log_access = log_access

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        incoming = None
        for key, value in scope["headers"]:
            if key == b"x-request-id":
                incoming = value.decode("latin-1")
                break
        request_id = accept_request_id(incoming)
        token = request_id_var.set(request_id)
        scope.setdefault("state", {})["request_id"] = request_id
        status = 0
        started = time.perf_counter()
        encoded_id = request_id.encode()

        async def send_wrapper(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
                headers = [
                    (k, v) for k, v in message.get("headers", []) if k.lower() != b"x-request-id"
                ]
                headers.append((REQUEST_ID_HEADER.encode(), encoded_id))
                message["headers"] = headers
            await send(message)

        try:
            await self.app(scope, receive, send_wrapper)
        finally:
            if self.log_access and scope["type"] == "http":
                access_log.info(
                    "request",
                    extra={
                        "method": scope["method"],
                        "path": scope["path"],
                        "status": status,
                        "duration_ms": round((time.perf_counter() - started) * 1000, 3),
                    },
                )
            request_id_var.reset(token)


class BodyTooLarge(Exception):
    pass


class BodyLimitMiddleware:
    """413 before reading when Content-Length is too big; 413 mid-stream when a chunked body
    grows past the limit. The app never sees more than `max_bytes`."""

    def __init__(self, app: ASGIApp, *, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for key, value in scope["headers"]:
            if key == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = -1
                if declared < 0 or declared > self.max_bytes:
                    await self._reject(scope, receive, send, declared)
                    return
                break
        received = 0
        too_large = False
        replaced = False
        started = False

        async def limited_receive() -> Message:
            nonlocal received, too_large
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    too_large = True
                    raise BodyTooLarge
            return message

        async def guarded_send(message: Message) -> None:
            # Frameworks may catch the read error and answer 400 themselves (FastAPI does);
            # whatever the app then sends is replaced by the 413 it deserves.
            nonlocal replaced, started
            if too_large:
                if not replaced and not started:
                    replaced = True
                    await self._reject(scope, receive, send, received)
                return
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, limited_receive, guarded_send)
        except BodyTooLarge:
            if not replaced and not started:
                replaced = True
                await self._reject(scope, receive, send, received)

    async def _reject(self, scope: Scope, receive: Receive, send: Send, size: int) -> None:
        detail = (
            f"request body exceeds the {self.max_bytes}-byte limit"
            if size >= 0
            else "invalid Content-Length header"
        )
        status = 413 if size >= 0 else 400
        response = problem_response(status, detail, instance=scope.get("path"))
        await response(scope, receive, send)
