"""Dependency aliases of the LLM server's routers."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from services.llm.engine.runtime import LLMRuntime
from shared.problem import ProblemError
from shared.settings.llm import LLMServerSettings


def get_settings(request: Request) -> LLMServerSettings:
    settings: LLMServerSettings = request.app.state.settings
    return settings


def get_runtime(request: Request) -> LLMRuntime:
    runtime: LLMRuntime | None = getattr(request.app.state, "runtime", None)
    if runtime is None:
        raise ProblemError(503, "models are not loaded", headers={"Retry-After": "5"})
    return runtime


SettingsDep = Annotated[LLMServerSettings, Depends(get_settings)]
RuntimeDep = Annotated[LLMRuntime, Depends(get_runtime)]
