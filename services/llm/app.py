"""App factory of the embedded OpenAI-compatible LLM server."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import anyio
from fastapi import FastAPI

from services.llm.engine.runtime import LLMRuntime
from services.llm.routers import chat, completions, embeddings, models
from shared.models.common import CheckResult
from shared.service_app import create_service_app
from shared.settings.llm import LLMServerSettings


@asynccontextmanager
async def _load_models(app: FastAPI) -> AsyncIterator[None]:
    settings: LLMServerSettings = app.state.settings
    app.state.runtime = None
    if settings.load_models:
        # Loading blocks start-up on purpose: the port opens (and /healthz answers) only once
        # requests can be served, which is what the launcher and compose healthchecks wait on.
        app.state.runtime = await anyio.to_thread.run_sync(LLMRuntime.load, settings)
    yield


async def _models_loaded(app: FastAPI) -> CheckResult:
    loaded = getattr(app.state, "runtime", None) is not None
    return CheckResult(name="models", ok=loaded, detail=None if loaded else "not loaded")


def create_app(settings: LLMServerSettings | None = None) -> FastAPI:
    app = create_service_app(
        name="llm",
        title="HRI LLM server",
        description="OpenAI-compatible completions (with logprobs and batched `n`), chat "
        "completions and embeddings over the embedded SmolLM2-135M-Instruct and "
        "all-MiniLM-L6-v2. Any OpenAI-compatible server can replace it (`LLM_BASE_URL`).",
        settings=settings or LLMServerSettings(),
        routers=[models.router, completions.router, chat.router, embeddings.router],
        lifespan=_load_models,
        readiness_checks=[_models_loaded],
    )
    app.state.cancelled = app.state.metrics.counter(
        "llm_generations_cancelled_total", "Generations stopped because the client left", []
    )
    return app
