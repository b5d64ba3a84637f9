"""App factory of the gateway: the platform's one front door.

Its own operations (health, readiness, metrics, the aggregated OpenAPI document, docs and
the operator console at `/console/`) are open; everything under `/v1/<service>/...` needs
an API key, is rate limited per key in Redis and is forwarded to the service, over HTTP or
WebSocket.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import httpx
from fastapi import FastAPI

from gateway.access import AccessControl
from gateway.console_files import console_routes
from gateway.dependencies import GatewayParts, ServiceClients
from gateway.http_proxy import HttpProxy
from gateway.openapi_source import AggregatedOpenAPI
from gateway.routers import interactions, meta
from gateway.routers.proxy import proxy_routes
from gateway.ws_proxy import WebSocketProxy
from shared.clients.clara import ClaraClient
from shared.clients.controller import ControllerClient
from shared.clients.planner import PlannerClient
from shared.clients.sim import SimClient
from shared.models.common import CheckResult
from shared.redis_store import RedisStore
from shared.service_app import create_service_app, redis_ready, run_check
from shared.settings.gateway import GatewaySettings


def _service_clients(settings: GatewaySettings, client: httpx.AsyncClient) -> ServiceClients:
    """The chain's typed clients, on the gateway's one connection pool."""
    urls = settings.upstreams
    return ServiceClients(
        sim=SimClient(urls["sim"], client=client) if "sim" in urls else None,
        clara=ClaraClient(urls["clara"], client=client) if "clara" in urls else None,
        planner=PlannerClient(urls["planner"], client=client) if "planner" in urls else None,
        controller=(
            ControllerClient(urls["controller"], client=client) if "controller" in urls else None
        ),
    )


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
    # The readiness checks read these two (shared.service_app.redis_ready, the probes below).
    app.state.store = store
    app.state.client = client
    app.state.parts = GatewayParts(
        settings=settings,
        store=store,
        access=AccessControl(settings, store),
        http_proxy=HttpProxy(
            transport, timeout, settings.upstreams, metrics, settings.retry_after_s
        ),
        ws_proxy=WebSocketProxy(
            settings.upstreams,
            metrics,
            open_timeout_s=settings.connect_timeout_s + 4,
            max_message_bytes=settings.ws_max_message_bytes,
        ),
        openapi=AggregatedOpenAPI(
            client, settings.upstreams, app.openapi(), settings.openapi_cache_s
        ),
        services=_service_clients(settings, client),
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


def create_app(settings: GatewaySettings | None = None) -> FastAPI:
    settings = settings or GatewaySettings()
    app = create_service_app(
        name="gateway",
        title="HRI platform gateway",
        description="One front door to the platform's services: `/v1/<service>/...` over REST "
        "and WebSocket, with API keys (`Authorization: Bearer <key>`), per-key rate limits, "
        "request ids and problem+json errors.",
        settings=settings,
        routers=[meta.router, interactions.router],
        lifespan=_lifespan,
        readiness_checks=[redis_ready, *(_upstream_check(n) for n in sorted(settings.upstreams))],
        serve_openapi=False,
    )
    app.router.routes.extend(console_routes())
    app.router.routes.extend(proxy_routes())
    return app
