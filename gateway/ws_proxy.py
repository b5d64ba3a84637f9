"""WebSocket proxy: `/v1/<service>/<path>` both ways, binary and text frames as they are,
close codes and reasons passed through in both directions.

The upstream handshake is made before the client's is accepted, so a service that refuses
(404 for an unknown session, 422 for a bad query) refuses the client with the same HTTP
status and body, and a dead service is a 503, all before any frame flows.
"""

from __future__ import annotations

import asyncio
import logging

import websockets
from starlette.responses import Response
from starlette.websockets import WebSocket, WebSocketDisconnect
from websockets.asyncio.client import ClientConnection
from websockets.exceptions import ConnectionClosed, InvalidStatus

from gateway.headers import WS_HANDSHAKE, upstream_request_headers
from gateway.upstream_path import BadTarget, upstream_path, upstream_query
from shared.metrics import ServiceMetrics
from shared.problem import problem_response
from shared.request_context import current_request_id, new_request_id

log = logging.getLogger(__name__)

# Codes a peer may not send in a close frame (RFC 6455 7.4.1), mapped to ones it may.
_UNSENDABLE = {1005: 1000, 1006: 1011, 1015: 1011}


def sendable(code: int | None) -> int:
    if code is None:
        return 1000
    return _UNSENDABLE.get(code, code)


class WebSocketProxy:
    def __init__(
        self,
        upstreams: dict[str, str],
        metrics: ServiceMetrics,
        *,
        open_timeout_s: float,
        max_message_bytes: int,
    ) -> None:
        self.upstreams = upstreams
        self.open_timeout_s = open_timeout_s
        self.max_message_bytes = max_message_bytes
        self.open_sockets = metrics.gauge(
            "gateway_websockets_open", "Proxied sockets open", ["service"]
        )
        self.messages = metrics.counter(
            "gateway_websocket_messages_total", "Frames relayed", ["service", "direction"]
        )

    async def refuse(
        self,
        websocket: WebSocket,
        status: int,
        detail: str,
        headers: dict[str, str] | None = None,
        close_code: int = 1008,
    ) -> None:
        """Deny with an HTTP response when the server supports it (ASGI denial extension),
        otherwise accept-and-close with a code and the reason."""
        if "websocket.http.response" in websocket.scope.get("extensions", {}):
            await websocket.send_denial_response(
                problem_response(status, detail, headers=headers, instance=websocket.url.path)
            )
            return
        await websocket.accept()
        await websocket.close(code=close_code, reason=detail[:120])

    async def _connect(self, websocket: WebSocket, service: str) -> ClientConnection | None:
        base = (
            self.upstreams[service].replace("http://", "ws://", 1).replace("https://", "wss://", 1)
        )
        query = upstream_query(websocket.scope).decode("latin-1")
        try:
            url = base + upstream_path(websocket.scope, service) + (f"?{query}" if query else "")
        except BadTarget as exc:
            await self.refuse(websocket, 400, f"bad request target: {exc}")
            return None
        headers = [
            (k.decode("latin-1"), v.decode("latin-1"))
            for k, v in upstream_request_headers(
                websocket.scope["headers"],
                current_request_id() or new_request_id(),
                websocket.client.host if websocket.client else None,
                f"/v1/{service}",
            )
            if k.lower() not in WS_HANDSHAKE
        ]
        protocols = [websockets.Subprotocol(p) for p in websocket.scope.get("subprotocols", [])]
        try:
            return await websockets.connect(
                url,
                additional_headers=headers,
                subprotocols=protocols or None,
                open_timeout=self.open_timeout_s,
                max_size=self.max_message_bytes,
                compression=None,
                ping_interval=None,
                user_agent_header=None,
            )
        except InvalidStatus as exc:
            upstream = exc.response
            if "websocket.http.response" in websocket.scope.get("extensions", {}):
                content_type = upstream.headers.get("content-type", "application/json")
                await websocket.send_denial_response(
                    Response(
                        bytes(upstream.body or b""),
                        status_code=upstream.status_code,
                        media_type=content_type,
                    )
                )
            else:
                await self.refuse(websocket, upstream.status_code, "upstream refused")
        except (OSError, TimeoutError, websockets.InvalidHandshake) as exc:
            log.warning(
                "websocket upstream unreachable", extra={"service": service, "error": repr(exc)}
            )
            await self.refuse(
                websocket,
                503,
                f"service {service!r} is unavailable",
                {"Retry-After": "2"},
                close_code=1013,
            )
        return None

    async def relay(self, websocket: WebSocket, service: str) -> None:
        upstream = await self._connect(websocket, service)
        if upstream is None:
            return
        gauge = self.open_sockets.labels(service)
        gauge.inc()
        try:
            await websocket.accept(subprotocol=upstream.subprotocol)
            await self._pump(websocket, upstream, service)
        finally:
            gauge.dec()
            await upstream.close()

    async def _pump(self, websocket: WebSocket, upstream: ClientConnection, service: str) -> None:
        to_upstream = self.messages.labels(service, "to_service")
        to_client = self.messages.labels(service, "to_client")

        async def client_to_upstream() -> None:
            while True:
                message = await websocket.receive()
                if message["type"] == "websocket.disconnect":
                    await upstream.close(
                        code=sendable(message.get("code")), reason=message.get("reason") or ""
                    )
                    return
                data = message.get("bytes")
                await upstream.send(data if data is not None else message.get("text", ""))
                to_upstream.inc()

        async def upstream_to_client() -> None:
            try:
                async for data in upstream:
                    if isinstance(data, bytes):
                        await websocket.send_bytes(data)
                    else:
                        await websocket.send_text(data)
                    to_client.inc()
            except ConnectionClosed:
                pass
            code = sendable(upstream.close_code if upstream.close_code is not None else 1006)
            reason = upstream.close_reason or ("upstream connection lost" if code == 1011 else "")
            try:
                await websocket.close(code=code, reason=reason)
            except (RuntimeError, WebSocketDisconnect):
                pass  # the client left first

        tasks = [
            asyncio.create_task(client_to_upstream()),
            asyncio.create_task(upstream_to_client()),
        ]
        try:
            done, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
            for task in pending:
                task.cancel()
            await asyncio.gather(*pending, return_exceptions=True)
            for task in done:
                exc = task.exception()
                if exc and not isinstance(exc, (WebSocketDisconnect, ConnectionClosed)):
                    log.warning("websocket relay error", extra={"error": repr(exc)})
        finally:
            for task in tasks:
                task.cancel()
