"""Settings of the controller service (VINE System 1)."""

from __future__ import annotations

from pathlib import Path

from pydantic import AliasChoices, Field
from pydantic_settings import SettingsConfigDict

from shared.registry import SERVICES
from shared.settings.base import (
    ModelServiceSettings,
    committed_checkpoints,
    trained_checkpoints,
)


class ControllerSettings(ModelServiceSettings):
    model_config = SettingsConfigDict(env_prefix="CONTROLLER_", extra="ignore")

    port: int = Field(default=SERVICES["controller"].port, ge=1, le=65535)
    checkpoint_dir: Path = Field(
        default_factory=lambda: trained_checkpoints("controller"),
        description="Folders `<task>-<policy>` (policy: subgoal | flat) written by `make "
        "train`; searched first.",
    )
    committed_checkpoint_dir: Path | None = Field(
        default_factory=lambda: committed_checkpoints("controller"),
        description="The small committed checkpoints (`models/vine/controller`), read for any "
        "(task, name) `checkpoint_dir` lacks; empty: none.",
    )
    sim_url: str = Field(
        default_factory=lambda: SERVICES["sim"].resolved_url(),
        validation_alias=AliasChoices("CONTROLLER_SIM_URL", "HRI_SIM_URL"),
        description="The simulator whose sessions executions drive (REST and WebSocket).",
    )
    planner_url: str = Field(
        default_factory=lambda: SERVICES["planner"].resolved_url(),
        validation_alias=AliasChoices("CONTROLLER_PLANNER_URL", "HRI_PLANNER_URL"),
        description="Where `plan_id`s are read (their trees drive replanning).",
    )
    default_policy: str = Field(
        default="plug_insertion-subgoal",
        pattern=r"^[a-z][a-z0-9_]*-(subgoal|flat)$",
        description="The policy the openpi-compatible WebSocket at `/` serves.",
    )
    max_executions: int = Field(default=4, ge=1, le=64, description="Running at once (429 above).")
    execution_ttl_s: float = Field(default=3600.0, gt=0, description="Finished ones kept for GET.")
    link_timeout_s: float = Field(
        default=30.0, gt=0, description="Longest wait for the simulator before an execution fails."
    )
    max_events: int = Field(default=5000, ge=10, description="Events kept per execution.")
    torch_threads: int = Field(default=1, ge=1, le=64)
