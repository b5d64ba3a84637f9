"""Settings of the CLARA command-understanding service."""

from __future__ import annotations

from pydantic import AliasChoices, Field
from pydantic_settings import SettingsConfigDict

from shared.registry import SERVICES
from shared.settings.base import ServiceSettings
from shared.settings.llm import CLARA_PLANNER


class ClaraSettings(ServiceSettings):
    model_config = SettingsConfigDict(env_prefix="CLARA_", extra="ignore")

    port: int = Field(default=SERVICES["clara"].port, ge=1, le=65535)
    llm_base_url: str | None = Field(
        default=None,
        validation_alias=AliasChoices("LLM_BASE_URL"),
        description="OpenAI-compatible /v1 base; the embedded llm service when unset.",
    )
    llm_model: str = Field(
        default=CLARA_PLANNER,
        description="Completion model id: the embedded llm service's adapted planner by "
        "default; set it for another server (empty: that server's default model).",
    )
    embedding_model: str | None = Field(default=None, description="Embedding model id.")
    default_threshold: float = Field(
        default=0.35, ge=0, description="Threshold of a robot never calibrated."
    )
    session_ttl_s: float = Field(default=1800.0, gt=0, description="Dialogue session TTL.")
    max_questions: int = Field(
        default=3, ge=1, le=10, description="Questions before a session gives up."
    )
    max_calibration_jobs: int = Field(
        default=4, ge=1, le=64, description="Calibration jobs running or queued (429 above)."
    )
    # Timeouts in layers, inner shorter than outer: one LLM call < one decision (several
    # calls) < the gateway's upstream timeout (120 s), so a slow LLM is named as slow by
    # CLARA instead of surfacing as the gateway's 504 (tests/unit/test_timeout_layers.py).
    llm_timeout_s: float = Field(default=45.0, gt=0, description="One LLM call's timeout.")
    decision_timeout_s: float = Field(
        default=100.0, gt=0, description="A whole decision's (503 'too slow' above)."
    )
    max_plan_tokens: int = Field(default=40, ge=8, le=512, description="Tokens per sampled plan.")
    max_text_tokens: int = Field(
        default=32, ge=8, le=512, description="Tokens of the explanation and the question."
    )

    @property
    def completion_model(self) -> str | None:
        """The `model` of CLARA's requests; None (the server's default) when set empty."""
        return self.llm_model or None
