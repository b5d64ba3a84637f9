"""Dependency aliases of the simulator's routers."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Path, Request

from shared.settings.sim import SimSettings
from sim.core.rendering import FrameRenderer
from sim.sessions import Session, SessionManager


def get_settings(request: Request) -> SimSettings:
    settings: SimSettings = request.app.state.settings
    return settings


def get_manager(request: Request) -> SessionManager:
    manager: SessionManager = request.app.state.sessions
    return manager


def get_renderer(request: Request) -> FrameRenderer:
    renderer: FrameRenderer = request.app.state.renderer
    return renderer


async def get_session(
    request: Request,
    session_id: Annotated[str, Path(min_length=1, max_length=64, description="Session id.")],
) -> Session:
    return await get_manager(request).get(session_id)


SettingsDep = Annotated[SimSettings, Depends(get_settings)]
ManagerDep = Annotated[SessionManager, Depends(get_manager)]
RendererDep = Annotated[FrameRenderer, Depends(get_renderer)]
SessionDep = Annotated[Session, Depends(get_session)]
