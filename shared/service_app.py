"""The service template: every process on the platform is built by `create_service_app`.

It wires what all services share so each service folder holds only its domain: settings on
`app.state.settings`, problem+json error handlers, request ids and JSON access logs, body
limits, Prometheus metrics, `/healthz` (liveness), `/readyz` (dependencies) and `/metrics`,
and stable operation ids. A service supplies routers, an optional lifespan and readiness
checks.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator, Awaitable, Callable, Sequence
from contextlib import AbstractAsyncContextManager, asynccontextmanager

from fastapi import APIRouter, FastAPI, Request
from fastapi.responses import JSONResponse

import shared
from shared.metrics import MetricsMiddleware, ServiceMetrics
from shared.middleware import BodyLimitMiddleware, RequestContextMiddleware
from shared.models.common import CheckResult, Health, Readiness
from shared.openapi_doc import install_openapi, operation_id
from shared.problem import install_problem_handlers
from shared.settings.base import ServiceSettings

ReadinessCheck = Callable[[FastAPI], Awaitable[CheckResult]]
Lifespan = Callable[[FastAPI], AbstractAsyncContextManager[None]]


async def run_check(
    name: str, check: Callable[[], Awaitable[object]], timeout_s: float = 2.0
) -> CheckResult:
    started = time.perf_counter()
    try:
        await asyncio.wait_for(check(), timeout_s)
    except Exception as exc:  # a failed dependency is a result, not an error
        return CheckResult(
            name=name,
            ok=False,
            detail=f"{type(exc).__name__}: {exc}"[:300],
            latency_ms=(time.perf_counter() - started) * 1000,
        )
    return CheckResult(name=name, ok=True, latency_ms=(time.perf_counter() - started) * 1000)


async def redis_ready(app: FastAPI) -> CheckResult:
    """Readiness check for services that keep a RedisStore on `app.state.store`."""
    return await run_check("redis", app.state.store.ping)


def _health_router(name: str, checks: Sequence[ReadinessCheck]) -> APIRouter:
    router = APIRouter(tags=["health"])

    @router.get("/healthz", response_model=Health, summary="Liveness")
    async def healthz() -> Health:
        return Health(status="ok", service=name, version=shared.__version__)

    @router.get(
        "/readyz",
        response_model=Readiness,
        summary="Readiness of every dependency",
        responses={503: {"model": Readiness, "description": "A dependency is down"}},
    )
    async def readyz(request: Request) -> JSONResponse:
        results = list(await asyncio.gather(*(check(request.app) for check in checks)))
        ready = all(r.ok for r in results)
        body = Readiness(status="ready" if ready else "not_ready", service=name, checks=results)
        return JSONResponse(body.model_dump(), status_code=200 if ready else 503)

    @router.get(
        "/metrics",
        summary="Prometheus metrics",
        response_class=JSONResponse,
        responses={
            200: {
                "content": {"text/plain": {"schema": {"type": "string"}}},
                "description": "Prometheus text exposition",
            }
        },
    )
    async def metrics(request: Request):
        return request.app.state.metrics.exposition()

    return router


def create_service_app(
    *,
    name: str,
    title: str,
    description: str,
    settings: ServiceSettings,
    routers: Sequence[APIRouter],
    lifespan: Lifespan | None = None,
    readiness_checks: Sequence[ReadinessCheck] = (),
    serve_openapi: bool = True,
) -> FastAPI:
    @asynccontextmanager
    async def app_lifespan(app: FastAPI) -> AsyncIterator[None]:
        if lifespan is None:
            yield
        else:
            async with lifespan(app):
                yield

    app = FastAPI(
        title=title,
        description=description,
        version=shared.__version__,
        lifespan=app_lifespan,
        generate_unique_id_function=operation_id,
        openapi_url="/openapi.json" if serve_openapi else None,
        docs_url="/docs" if serve_openapi else None,
        redoc_url=None,
    )
    app.state.settings = settings
    app.state.service_name = name
    app.state.metrics = ServiceMetrics(name)
    install_problem_handlers(app)
    app.include_router(_health_router(name, readiness_checks))
    for router in routers:
        app.include_router(router)
    install_openapi(app)
    # Starlette wraps in reverse order: the request context is outermost so every log line,
    # including a 413 from the body limit, carries the request id.
    app.add_middleware(MetricsMiddleware, metrics=app.state.metrics)
    app.add_middleware(BodyLimitMiddleware, max_bytes=settings.max_body_bytes)
    app.add_middleware(RequestContextMiddleware)
    return app
