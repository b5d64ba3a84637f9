"""Dependency aliases of the persona service's routers."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from services.persona.infusion_jobs import InfusionJobs
from services.persona.sessions import SessionManager
from services.persona.stores import DatabaseStore, PersonaStore
from shared.settings.persona import PersonaSettings


def get_settings(request: Request) -> PersonaSettings:
    settings: PersonaSettings = request.app.state.settings
    return settings


def get_personas(request: Request) -> PersonaStore:
    personas: PersonaStore = request.app.state.personas
    return personas


def get_databases(request: Request) -> DatabaseStore:
    databases: DatabaseStore = request.app.state.databases
    return databases


def get_jobs(request: Request) -> InfusionJobs:
    jobs: InfusionJobs = request.app.state.infusion_jobs
    return jobs


def get_sessions(request: Request) -> SessionManager:
    sessions: SessionManager = request.app.state.sessions
    return sessions


SettingsDep = Annotated[PersonaSettings, Depends(get_settings)]
PersonasDep = Annotated[PersonaStore, Depends(get_personas)]
DatabasesDep = Annotated[DatabaseStore, Depends(get_databases)]
InfusionJobsDep = Annotated[InfusionJobs, Depends(get_jobs)]
SessionsDep = Annotated[SessionManager, Depends(get_sessions)]
