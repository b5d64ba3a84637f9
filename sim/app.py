"""App factory of the MuJoCo simulator service."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI

from shared.redis_store import RedisStore
from shared.service_app import create_service_app, redis_ready
from shared.settings.sim import SimSettings
from sim.core.rendering import process_renderer
from sim.routers import sessions, stream, tasks
from sim.session_store import SessionStore
from sim.sessions import SessionManager


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    settings: SimSettings = app.state.settings
    store = RedisStore(str(settings.redis_url))
    app.state.store = store
    app.state.sessions = SessionManager(
        SessionStore(store, settings.session_idle_ttl_s),
        settings.max_sessions,
        settings.session_idle_ttl_s,
    )
    app.state.renderer = process_renderer()
    try:
        yield
    finally:
        await store.close()


def create_app(settings: SimSettings | None = None) -> FastAPI:
    return create_service_app(
        name="sim",
        title="HRI MuJoCo simulator",
        description="MuJoCo tasks (plug insertion, tabletop) on a Franka Panda with joint-"
        "position control at 20 Hz: sessions over REST, action chunks over a WebSocket "
        "stream (msgpack-numpy or JSON), renders, recorded episodes.",
        settings=settings or SimSettings(),
        routers=[tasks.router, sessions.router, stream.router],
        lifespan=_lifespan,
        readiness_checks=[redis_ready],
    )
