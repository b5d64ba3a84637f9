"""App factory of the planner, VINE's System 2 (section 3.4.3, Algorithm 1)."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import torch
from fastapi import FastAPI

from services.planner.planner_registry import PlannerRegistry
from services.planner.planning import Planning
from services.planner.routers import planners, plans
from shared.clients.sim import SimClient
from shared.redis_store import RedisStore
from shared.service_app import create_service_app, redis_ready
from shared.settings.planner import PlannerSettings


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    settings: PlannerSettings = app.state.settings
    torch.set_num_threads(settings.torch_threads)
    store = RedisStore(str(settings.redis_url))
    sim = SimClient(settings.sim_url, timeout_s=30)
    app.state.store = store
    app.state.sim = sim
    app.state.registry = PlannerRegistry(settings.checkpoint_dirs)
    app.state.planning = Planning(app.state.registry)
    try:
        yield
    finally:
        await sim.aclose()
        await store.close()


def create_app(settings: PlannerSettings | None = None) -> FastAPI:
    return create_service_app(
        name="planner",
        title="HRI planner (VINE System 2)",
        description="VINE's System 2 (section 3.4.3): plans an instruction as a path of "
        "scene-graph subgoals by batched tree search (Algorithm 1) with a value learned from "
        "successes and failures; the Chain and Tree variants of the ablation on request.",
        settings=settings or PlannerSettings(),
        routers=[plans.router, planners.router],
        lifespan=_lifespan,
        readiness_checks=[redis_ready],
    )
