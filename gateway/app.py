"""App factory of the gateway: the platform's one front door.

Its own operations (health, readiness, metrics, the aggregated OpenAPI document and docs)
are open; everything under `/v1/<service>/...` needs an API key, is rate limited per key
in Redis and is forwarded to the service, over HTTP or WebSocket.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import httpx
from fastapi import APIRouter, FastAPI, Request
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse, JSONResponse
from starlette.responses import Response
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket

from gateway.access import AccessControl
from gateway.http_proxy import HttpProxy
from gateway.interactions import router as interactions_router
from gateway.openapi_source import AggregatedOpenAPI
from gateway.ws_proxy import WebSocketProxy
from shared.models.common import CheckResult
from shared.problem import problem_response
from shared.redis_store import RedisStore
from shared.service_app import create_service_app, redis_ready, run_check
from shared.settings.gateway import GatewaySettings

PROXY_METHODS = ["GET", "POST", "PUT", "PATCH", "DELETE", "HEAD", "OPTIONS"]


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    settings: GatewaySettings = app.state.settings
    limits = httpx.Limits(
        max_connections=settings.max_connections, max_keepalive_connections=settings.max_connections
    )
    timeout = httpx.Timeout(
        settings.upstream_timeout_s,
        connect=settings.connect_timeout_s,
        pool=settings.connect_timeout_s,
    )
    transport = httpx.AsyncHTTPTransport(limits=limits, retries=0)
    client = httpx.AsyncClient(
        transport=transport, timeout=timeout, follow_redirects=False, trust_env=False
    )
    store = RedisStore(str(settings.redis_url))
    metrics = app.state.metrics
    app.state.store = store
    app.state.client = client
    app.state.access = AccessControl(settings, store)
    app.state.http_proxy = HttpProxy(
        transport, timeout, settings.upstreams, metrics, settings.retry_after_s
    )
    app.state.ws_proxy = WebSocketProxy(
        settings.upstreams,
        metrics,
        open_timeout_s=settings.connect_timeout_s + 4,
        max_message_bytes=settings.ws_max_message_bytes,
    )
    app.state.openapi_source = AggregatedOpenAPI(
        client, settings.upstreams, app.openapi(), settings.openapi_cache_s
    )
    try:
        yield
    finally:
        await client.aclose()
        await store.close()


def _upstream_check(name: str):
    async def check(app: FastAPI) -> CheckResult:
        base = app.state.settings.upstreams[name]

        async def probe() -> None:
            response = await app.state.client.get(f"{base}/healthz", timeout=2.0)
            response.raise_for_status()

        return await run_check(f"service:{name}", probe)

    return check


def _meta_router() -> APIRouter:
    router = APIRouter()

    @router.get("/openapi.json", include_in_schema=False)
    async def openapi(request: Request) -> JSONResponse:
        return JSONResponse(await request.app.state.openapi_source.document())

    @router.get("/docs", include_in_schema=False)
    async def docs() -> HTMLResponse:
        return get_swagger_ui_html(openapi_url="/openapi.json", title="HRI platform API")

    return router


async def _proxy_http(request: Request) -> Response:
    app = request.app
    _, refusal = await app.state.access.admit(request.headers.get("authorization"))
    if refusal is not None:
        return problem_response(
            refusal.status, refusal.detail, headers=refusal.headers, instance=request.url.path
        )
    service = request.path_params["service"]
    proxy: HttpProxy = app.state.http_proxy
    if service not in proxy.upstreams:
        return proxy.unknown_service(service, request.url.path)
    return await proxy.forward(request, service)


async def _proxy_ws(websocket: WebSocket) -> None:
    app = websocket.app
    proxy: WebSocketProxy = app.state.ws_proxy
    _, refusal = await app.state.access.admit(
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


def create_app(settings: GatewaySettings | None = None) -> FastAPI:
    settings = settings or GatewaySettings()
    app = create_service_app(
        name="gateway",
        title="HRI platform gateway",
        description="One front door to the platform's services: `/v1/<service>/...` over REST "
        "and WebSocket, with API keys (`Authorization: Bearer <key>`), per-key rate limits, "
        "request ids and problem+json errors.",
        settings=settings,
        routers=[_meta_router(), interactions_router],
        lifespan=_lifespan,
        readiness_checks=[redis_ready, *(_upstream_check(n) for n in sorted(settings.upstreams))],
        serve_openapi=False,
    )
    for path in ("/v1/{service}/{path:path}", "/v1/{service}"):
        app.router.routes.append(
            Route(path, _proxy_http, methods=PROXY_METHODS, include_in_schema=False)
        )
        app.router.routes.append(WebSocketRoute(path, _proxy_ws))
    return app
