"""App factory of the persona service (MASK, chapter 4)."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI

from services.persona.infusion_jobs import InfusionJobs
from services.persona.llm_choices import LLMChoiceModel
from services.persona.routers import personas, sessions
from services.persona.sessions import SessionManager
from services.persona.shipped_databases import load_shipped
from services.persona.sim_drive import sim_driver_factory
from services.persona.stores import DatabaseStore, PersonaStore
from shared.clients.llm import LLMClient
from shared.models.common import CheckResult
from shared.redis_store import STORE_ERRORS, RedisStore
from shared.service_app import create_service_app, redis_ready, run_check
from shared.settings.persona import PerceptionSettings, PersonaSettings


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    settings: PersonaSettings = app.state.settings
    store = RedisStore(str(settings.redis_url))
    client = LLMClient(settings.llm_base_url, timeout_s=settings.llm_timeout_s)
    app.state.store = store
    app.state.llm = client
    app.state.personas = PersonaStore(store)
    app.state.databases = DatabaseStore(store)
    app.state.infusion_jobs = InfusionJobs(
        store,
        app.state.personas,
        app.state.databases,
        LLMChoiceModel(
            client,
            settings.llm_model,
            attempts=settings.llm_attempts,
            backoff_s=settings.llm_backoff_s,
        ),
        settings.llm_model,
        max_pending=settings.max_infusion_jobs,
    )
    app.state.sessions = SessionManager(
        store,
        app.state.personas,
        app.state.databases,
        settings.llm_model,
        PerceptionSettings(),
        max_sessions=settings.max_sessions,
        ttl_s=settings.session_ttl_s,
        driver_factory=sim_driver_factory(settings.sim_url),
    )
    try:
        await load_shipped(app.state.databases, settings.llm_model)
    except STORE_ERRORS:  # Redis down at start: they are loaded at the next start
        pass
    app.state.infusion_jobs.start_resuming()
    try:
        yield
    finally:
        await app.state.infusion_jobs.close()
        await app.state.sessions.close()
        await client.aclose()
        await store.close()


async def _llm_ready(app: FastAPI) -> CheckResult:
    return await run_check("llm", app.state.llm.models)


def create_app(settings: PersonaSettings | None = None) -> FastAPI:
    return create_service_app(
        name="persona",
        title="HRI persona (MASK)",
        description="MASK (chapter 4): turns people's body poses into persona-consistent "
        "motion and facial expression. An LLM writes each persona's behaviour database "
        "(section 4.3.2); pose frames stream in, and the perception engine's cues, the "
        "refined curiosity and the database choose the robot's next state.",
        settings=settings or PersonaSettings(),
        routers=[personas.router, sessions.router],
        lifespan=_lifespan,
        readiness_checks=[redis_ready, _llm_ready],
    )
