"""Dependency aliases of CLARA's routers."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from services.clara.calibration import CalibrationJobs
from services.clara.engine.pipeline import Clara
from services.clara.engine.stores import DialogueStore, ProfileStore
from services.clara.interactive_gate import InteractiveGate
from shared.settings.clara import ClaraSettings


def get_settings(request: Request) -> ClaraSettings:
    settings: ClaraSettings = request.app.state.settings
    return settings


def get_clara(request: Request) -> Clara:
    clara: Clara = request.app.state.clara
    return clara


def get_profiles(request: Request) -> ProfileStore:
    profiles: ProfileStore = request.app.state.profiles
    return profiles


def get_dialogues(request: Request) -> DialogueStore:
    dialogues: DialogueStore = request.app.state.dialogues
    return dialogues


def get_jobs(request: Request) -> CalibrationJobs:
    jobs: CalibrationJobs = request.app.state.calibration_jobs
    return jobs


def get_gate(request: Request) -> InteractiveGate:
    gate: InteractiveGate = request.app.state.gate
    return gate


SettingsDep = Annotated[ClaraSettings, Depends(get_settings)]
ClaraDep = Annotated[Clara, Depends(get_clara)]
ProfilesDep = Annotated[ProfileStore, Depends(get_profiles)]
DialoguesDep = Annotated[DialogueStore, Depends(get_dialogues)]
CalibrationJobsDep = Annotated[CalibrationJobs, Depends(get_jobs)]
GateDep = Annotated[InteractiveGate, Depends(get_gate)]
