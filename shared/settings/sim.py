"""Settings of the MuJoCo simulator service."""

from __future__ import annotations

from pydantic import Field
from pydantic_settings import SettingsConfigDict

from shared.registry import SERVICES
from shared.settings.base import ServiceSettings


class SimSettings(ServiceSettings):
    model_config = SettingsConfigDict(env_prefix="SIM_", extra="ignore")

    port: int = Field(default=SERVICES["sim"].port, ge=1, le=65535)
    max_sessions: int = Field(default=32, ge=1, description="Sessions held at once (429 above).")
    session_idle_ttl_s: float = Field(
        default=3600.0, gt=0, description="An untouched session expires after this."
    )
    watchdog_s: float = Field(
        default=1.0, gt=0, description="Stream silence after which the arm is held."
    )
    max_chunk: int = Field(default=64, ge=1, le=1024, description="Actions per stream frame.")
    max_render_pixels: int = Field(
        default=640 * 480, ge=64 * 64, description="Largest width x height a render may ask for."
    )
    stream_frame_bytes: int = Field(
        default=4 * 1024 * 1024, ge=1024, description="Largest stream frame accepted."
    )
    checkpoint_every_ticks: int = Field(
        default=20, ge=1, description="Stream ticks between Redis checkpoints."
    )
