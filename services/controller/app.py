"""App factory of the controller, VINE's System 1 (section 3.4.4)."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import torch
from fastapi import FastAPI

from services.controller.executions import ExecutionManager
from services.controller.policy_registry import PolicyRegistry
from services.controller.routers import executions, policies
from shared.clients.planner import PlannerClient
from shared.clients.sim import SimClient
from shared.redis_store import RedisStore
from shared.service_app import create_service_app, redis_ready
from shared.settings.controller import ControllerSettings


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    settings: ControllerSettings = app.state.settings
    torch.set_num_threads(settings.torch_threads)
    store = RedisStore(str(settings.redis_url))
    app.state.store = store
    app.state.sim = SimClient(settings.sim_url, timeout_s=settings.link_timeout_s)
    app.state.planner = PlannerClient(settings.planner_url, timeout_s=settings.link_timeout_s)
    app.state.registry = PolicyRegistry(settings.checkpoint_dirs)
    app.state.executions = ExecutionManager(
        app.state.registry,
        store,
        settings.sim_url,
        max_executions=settings.max_executions,
        ttl_s=settings.execution_ttl_s,
        link_timeout_s=settings.link_timeout_s,
        max_events=settings.max_events,
    )
    try:
        yield
    finally:
        await app.state.executions.close()
        await app.state.sim.aclose()
        await app.state.planner.aclose()
        await store.close()


def create_app(settings: ControllerSettings | None = None) -> FastAPI:
    return create_service_app(
        name="controller",
        title="HRI controller (VINE System 1)",
        description="VINE's System 1 (section 3.4.4): a flow-matching action-chunk policy with "
        "a learned done head executes a plan's subgoals in a simulator session over its "
        "WebSocket stream, with uncertainty-triggered replanning; the same policy is served "
        "to openpi clients at `WS /`.",
        settings=settings or ControllerSettings(),
        routers=[executions.router, policies.router],
        lifespan=_lifespan,
        readiness_checks=[redis_ready],
    )
