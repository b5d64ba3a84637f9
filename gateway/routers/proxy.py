"""`/v1/<service>/<path>` over REST and WebSocket: admitted by API key and rate limit, then
forwarded to the service (gateway/http_proxy.py, gateway/ws_proxy.py). Plain Starlette
routes: they carry no schema of their own (each service's is in the aggregated document)."""

from __future__ import annotations

from starlette.requests import Request
from starlette.responses import Response
from starlette.routing import BaseRoute, Route, WebSocketRoute
from starlette.websockets import WebSocket

from gateway.dependencies import parts_of
from shared.problem import allowed_methods, problem_response

PROXY_METHODS = ["GET", "POST", "PUT", "PATCH", "DELETE", "HEAD", "OPTIONS"]


async def proxy_http(request: Request) -> Response:
    parts = parts_of(request)
    _, refusal = await parts.access.admit(request.headers.get("authorization"))
    if refusal is not None:
        return problem_response(
            refusal.status, refusal.detail, headers=refusal.headers, instance=request.url.path
        )
    service = request.path_params["service"]
    own = allowed_methods(request)  # a path of the gateway's own (interactions), wrong method
    if own:
        return problem_response(
            405,
            f"{request.method} is not allowed here",
            headers={"Allow": ", ".join(own)},
            instance=request.url.path,
        )
    if service not in parts.http_proxy.upstreams:
        return parts.http_proxy.unknown_service(service, request.url.path)
    return await parts.http_proxy.forward(request, service)


async def proxy_ws(websocket: WebSocket) -> None:
    parts = parts_of(websocket)
    proxy = parts.ws_proxy
    _, refusal = await parts.access.admit(
        websocket.headers.get("authorization"), websocket.query_params.get("access_token")
    )
    if refusal is not None:
        await proxy.refuse(websocket, refusal.status, refusal.detail, refusal.headers)
        return
    service = websocket.path_params["service"]
    if service not in proxy.upstreams:
        known = ", ".join(sorted(proxy.upstreams))
        await proxy.refuse(websocket, 404, f"unknown service {service!r}; known: {known}")
        return
    await proxy.relay(websocket, service)


def proxy_routes() -> list[BaseRoute]:
    routes: list[BaseRoute] = []
    for path in ("/v1/{service}/{path:path}", "/v1/{service}"):
        routes.append(Route(path, proxy_http, methods=PROXY_METHODS, include_in_schema=False))
        routes.append(WebSocketRoute(path, proxy_ws))
    return routes
