"""App factory of CLARA, the command-understanding service."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI

from services.clara.calibration import CalibrationJobs
from services.clara.engine.language_model import OpenAICompatibleModel
from services.clara.engine.pipeline import Clara
from services.clara.engine.stores import DialogueStore, ProfileStore
from services.clara.interactive_gate import InteractiveGate
from services.clara.routers import classify, robots, sessions
from shared.clients.llm import LLMClient
from shared.models.common import CheckResult
from shared.redis_store import RedisStore
from shared.service_app import create_service_app, redis_ready, run_check
from shared.settings.clara import ClaraSettings


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    settings: ClaraSettings = app.state.settings
    store = RedisStore(str(settings.redis_url))
    client = LLMClient(settings.llm_base_url, timeout_s=settings.llm_timeout_s)
    app.state.store = store
    app.state.llm = client
    app.state.clara = Clara(
        OpenAICompatibleModel(client, settings.completion_model, settings.embedding_model)
    )
    app.state.profiles = ProfileStore(store, settings.default_threshold)
    app.state.dialogues = DialogueStore(store, settings.session_ttl_s)
    app.state.gate = InteractiveGate()
    app.state.calibration_jobs = CalibrationJobs(
        store,
        app.state.clara,
        app.state.profiles,
        settings.max_plan_tokens,
        max_pending=settings.max_calibration_jobs,
        gate=app.state.gate,
    )
    try:
        yield
    finally:
        await app.state.calibration_jobs.close()
        await client.aclose()
        await store.close()


async def _llm_ready(app: FastAPI) -> CheckResult:
    return await run_check("llm", app.state.llm.models)


def create_app(settings: ClaraSettings | None = None) -> FastAPI:
    return create_service_app(
        name="clara",
        title="HRI CLARA",
        description="CLARA (sections 3.6-3.9): classifies a command as clear, ambiguous or "
        "infeasible for a robot in a scene by context sampling (Eq. 3.5), asks a clarifying "
        "question when it is ambiguous and explains when it is infeasible.",
        settings=settings or ClaraSettings(),
        routers=[classify.router, sessions.router, robots.router],
        lifespan=_lifespan,
        readiness_checks=[redis_ready, _llm_ready],
    )
