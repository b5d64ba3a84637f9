"""Dependency aliases of the planner's routers."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from services.planner.planner_registry import PlannerRegistry
from services.planner.planning import Planning
from shared.clients.sim import SimClient
from shared.redis_store import RedisStore
from shared.settings.planner import PlannerSettings


def get_settings(request: Request) -> PlannerSettings:
    settings: PlannerSettings = request.app.state.settings
    return settings


def get_planning(request: Request) -> Planning:
    planning: Planning = request.app.state.planning
    return planning


def get_registry(request: Request) -> PlannerRegistry:
    registry: PlannerRegistry = request.app.state.registry
    return registry


def get_store(request: Request) -> RedisStore:
    store: RedisStore = request.app.state.store
    return store


def get_sim(request: Request) -> SimClient:
    sim: SimClient = request.app.state.sim
    return sim


SettingsDep = Annotated[PlannerSettings, Depends(get_settings)]
PlanningDep = Annotated[Planning, Depends(get_planning)]
RegistryDep = Annotated[PlannerRegistry, Depends(get_registry)]
StoreDep = Annotated[RedisStore, Depends(get_store)]
SimDep = Annotated[SimClient, Depends(get_sim)]
