"""Settings of the planner service (VINE System 2)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import AliasChoices, Field
from pydantic_settings import SettingsConfigDict

from shared.registry import SERVICES
from shared.settings.base import (
    ModelServiceSettings,
    committed_checkpoints,
    trained_checkpoints,
)


class PlannerSettings(ModelServiceSettings):
    model_config = SettingsConfigDict(env_prefix="PLANNER_", extra="ignore")

    port: int = Field(default=SERVICES["planner"].port, ge=1, le=65535)
    checkpoint_dir: Path = Field(
        default_factory=lambda: trained_checkpoints("planner"),
        description="Folders `<task>-<variant>` written by `make train`; searched first.",
    )
    committed_checkpoint_dir: Path | None = Field(
        default_factory=lambda: committed_checkpoints("planner"),
        description="The small committed checkpoints (`models/vine/planner`), read for any "
        "(task, name) `checkpoint_dir` lacks; empty: none.",
    )
    sim_url: str = Field(
        default_factory=lambda: SERVICES["sim"].resolved_url(),
        validation_alias=AliasChoices("PLANNER_SIM_URL", "HRI_SIM_URL"),
        description="Where scene graphs of simulator sessions are read.",
    )
    scene_graph_boxes: Literal["segmentation", "projection"] = Field(
        default="segmentation", description="Box source of scene graphs read from the simulator."
    )
    plan_ttl_s: float = Field(default=3600.0, gt=0, description="Plans kept for GET.")
    torch_threads: int = Field(default=2, ge=1, le=64)
