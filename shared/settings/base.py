"""Settings every service has: where it listens, how much it accepts, where Redis is."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import AliasChoices, Field, RedisDsn, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

DEFAULT_REDIS_URL = "redis://127.0.0.1:6379/0"
REPO_ROOT = Path(__file__).resolve().parents[2]


def trained_checkpoints(kind: str) -> Path:
    """Where `make train` writes a model service's checkpoints (`planner`, `controller`)."""
    return REPO_ROOT / ".cache" / "checkpoints" / kind


def committed_checkpoints(kind: str) -> Path:
    """The small checkpoints committed for `make demo` on a fresh clone."""
    return REPO_ROOT / "models" / "vine" / kind


class ServiceSettings(BaseSettings):
    model_config = SettingsConfigDict(extra="ignore", validate_default=True)

    environment: Literal["development", "production"] = Field(
        default="development",
        validation_alias=AliasChoices("HRI_ENV"),
        description="`production` refuses development secrets.",
    )
    host: str = Field(default="127.0.0.1", description="Interface to listen on.")
    port: int = Field(default=8000, ge=1, le=65535, description="TCP port to listen on.")
    log_level: Literal["debug", "info", "warning", "error"] = Field(
        default="info", validation_alias=AliasChoices("HRI_LOG_LEVEL")
    )
    max_body_bytes: int = Field(
        default=8 * 1024 * 1024, ge=1024, description="Largest request body accepted (413 above)."
    )
    redis_url: RedisDsn = Field(
        default=RedisDsn(DEFAULT_REDIS_URL),
        validation_alias=AliasChoices("REDIS_URL"),
        description="Redis for all cross-request state. The launcher sets it to its embedded "
        "server when unset.",
    )


class ModelServiceSettings(ServiceSettings):
    """A service that serves trained checkpoints (the planner, the controller): each sets
    the two folders' defaults for its kind; `checkpoint_dirs` is the search path its
    registry reads, `make train`'s folder first (shared/checkpoint_registry.py)."""

    checkpoint_dir: Path
    committed_checkpoint_dir: Path | None

    @field_validator("committed_checkpoint_dir", mode="before")
    @classmethod
    def _empty_is_none(cls, value: object) -> object:
        return None if value == "" else value

    @property
    def checkpoint_dirs(self) -> list[Path]:
        return [self.checkpoint_dir] + (
            [self.committed_checkpoint_dir] if self.committed_checkpoint_dir else []
        )
