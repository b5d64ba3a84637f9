"""Dependency aliases of the controller's routers."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from services.controller.executions import ExecutionManager
from services.controller.policy_registry import PolicyRegistry
from shared.clients.planner import PlannerClient
from shared.clients.sim import SimClient
from shared.settings.controller import ControllerSettings


def get_settings(request: Request) -> ControllerSettings:
    settings: ControllerSettings = request.app.state.settings
    return settings


def get_manager(request: Request) -> ExecutionManager:
    manager: ExecutionManager = request.app.state.executions
    return manager


def get_registry(request: Request) -> PolicyRegistry:
    registry: PolicyRegistry = request.app.state.registry
    return registry


def get_planner(request: Request) -> PlannerClient:
    planner: PlannerClient = request.app.state.planner
    return planner


def get_sim(request: Request) -> SimClient:
    sim: SimClient = request.app.state.sim
    return sim


SettingsDep = Annotated[ControllerSettings, Depends(get_settings)]
ManagerDep = Annotated[ExecutionManager, Depends(get_manager)]
RegistryDep = Annotated[PolicyRegistry, Depends(get_registry)]
PlannerDep = Annotated[PlannerClient, Depends(get_planner)]
SimDep = Annotated[SimClient, Depends(get_sim)]
