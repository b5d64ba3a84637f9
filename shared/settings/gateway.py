"""Gateway settings: keys, limits, timeouts and the upstream address of every service."""

from __future__ import annotations

import os
from typing import Annotated

from pydantic import AliasChoices, Field, field_validator, model_validator
from pydantic_settings import NoDecode, SettingsConfigDict

from shared.registry import GATEWAY, SERVICES
from shared.settings.base import ServiceSettings

# Documented in the README; accepted only while HRI_ENV=development and HRI_API_KEYS is unset.
DEV_API_KEY = "hri-dev-key"


class GatewaySettings(ServiceSettings):
    model_config = SettingsConfigDict(env_prefix="HRI_GATEWAY_", extra="ignore")

    port: int = Field(default=GATEWAY.port, ge=1, le=65535)
    api_keys: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        validation_alias=AliasChoices("HRI_API_KEYS"),
        description="Comma-separated keys accepted as `Authorization: Bearer <key>`.",
    )
    rate_limit_per_s: float = Field(
        default=200.0, gt=0, description="Sustained requests/s per key."
    )
    rate_limit_burst: int = Field(default=400, ge=1, description="Requests a key may send at once.")
    upstream_timeout_s: float = Field(default=120.0, gt=0, description="Read timeout (504 above).")
    connect_timeout_s: float = Field(default=1.0, gt=0, description="Connect timeout (503).")
    retry_after_s: int = Field(default=2, ge=1, description="Retry-After sent with 503/504.")
    max_connections: int = Field(default=512, ge=1, description="Pooled upstream connections.")
    openapi_cache_s: float = Field(default=30.0, ge=0, description="Aggregated OpenAPI cache.")
    ws_max_message_bytes: int = Field(default=16 * 1024 * 1024, ge=1024)
    upstreams: dict[str, str] = Field(
        default_factory=dict,
        description="Service name -> base URL; defaults from the registry and HRI_<NAME>_URL.",
    )

    @field_validator("api_keys", mode="before")
    @classmethod
    def _split_keys(cls, value: object) -> object:
        if isinstance(value, str):
            return [k.strip() for k in value.split(",") if k.strip()]
        return value

    @model_validator(mode="after")
    def _resolve(self) -> GatewaySettings:
        for name, spec in SERVICES.items():
            self.upstreams.setdefault(name, os.environ.get(spec.url_env, spec.default_url()))
        self.upstreams = {k: v.rstrip("/") for k, v in self.upstreams.items()}
        if self.environment == "production":
            if not self.api_keys or DEV_API_KEY in self.api_keys:
                raise ValueError("HRI_API_KEYS must be set to real keys when HRI_ENV=production")
        if any(len(k) < 8 for k in self.api_keys):
            raise ValueError("HRI_API_KEYS: every key must be at least 8 characters")
        return self

    def accepted_keys(self) -> list[str]:
        return self.api_keys or [DEV_API_KEY]
