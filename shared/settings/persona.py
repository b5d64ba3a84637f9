"""The persona service's settings, read from `PERSONA_*` variables: the service's own and the
perception's (section 4.3.3), which are persona-independent, so every persona reads people
the same way."""

from __future__ import annotations

from pydantic import AliasChoices, BaseModel, Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from shared.registry import SERVICES
from shared.settings.base import ServiceSettings


class CuriosityWeights(BaseModel):
    """Eq. 4.4's weights. Distance counts against curiosity (w_d < 0: a nearer person is
    more interesting); the others for it."""

    distance: float = Field(default=-0.5, description="w_d, per metre from the robot.")
    hands: float = Field(default=1.0, description="w_h, per raised hand.")
    hand_speed: float = Field(default=0.5, description="w_v, per m/s of each hand.")
    gaze: float = Field(default=1.0, description="w_g, times the gaze function g in [-1, 1].")
    approach: float = Field(default=1.0, description="w_a, per m/s towards the robot.")


class PerceptionSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="PERSONA_", extra="ignore")

    gaze_threshold: float = Field(
        default=0.5, ge=-1, le=1, description="t_g: gaze when g (a cosine) is above it."
    )
    distance_threshold_m: float = Field(
        default=1.5, gt=0, description="t_d: close when the nose is nearer (floor plane)."
    )
    wave_speed_m_s: float = Field(
        default=0.6, gt=0, description="t_v: waving when a hand moves faster (relative, mean)."
    )
    wave_window_s: float = Field(
        default=0.5, gt=0, description="The window a hand's mean speed is read over."
    )
    approach_speed_m_s: float = Field(
        default=0.15, gt=0, description="t_a: approaching or leaving when faster."
    )
    approach_window_s: float = Field(
        default=1.0, gt=0, description="L_v: the nose's track the approach speed is read over."
    )
    hold_s: float = Field(
        default=0.3, ge=0, description="Hysteresis: a new cue value must hold this long."
    )
    forget_s: float = Field(
        default=1.5, gt=0, description="A person not seen for this long has left."
    )
    habituation_s: float = Field(
        default=1.0, gt=0, description="Theta(t) = 1 - exp(-t / this): short sightings count less."
    )
    robot_head: tuple[float, float, float] = Field(
        default=(0.0, 0.0, 1.2), description="Where gaze is aimed at, in the robot frame (m)."
    )
    weights: CuriosityWeights = Field(default_factory=CuriosityWeights)


class PersonaSettings(ServiceSettings):
    model_config = SettingsConfigDict(env_prefix="PERSONA_", extra="ignore")

    port: int = Field(default=SERVICES["persona"].port, ge=1, le=65535)
    llm_base_url: str | None = Field(
        default=None,
        validation_alias=AliasChoices("LLM_BASE_URL"),
        description="OpenAI-compatible /v1 base; the embedded llm service when unset.",
    )
    llm_model: str = Field(
        default="SmolLM2-135M-Instruct",
        description="Model the infuser asks (and the databases' version names).",
    )
    llm_timeout_s: float = Field(default=60.0, gt=0, description="One LLM call's timeout.")
    llm_attempts: int = Field(default=4, ge=1, le=20, description="Tries per LLM answer.")
    llm_backoff_s: float = Field(default=1.0, ge=0, description="First retry's wait (doubles).")
    max_infusion_jobs: int = Field(
        default=8, ge=1, le=64, description="Infusion jobs running or queued (429 above)."
    )
    sim_url: str | None = Field(
        default=None,
        validation_alias=AliasChoices("PERSONA_SIM_URL", "HRI_SIM_URL"),
        description="The simulator driven by sessions with drive_sim; the registry's if unset.",
    )
    max_sessions: int = Field(default=64, ge=1, le=10_000, description="Live sessions (429 above).")
    session_ttl_s: float = Field(default=3600.0, gt=0, description="An idle session's lifetime.")
    max_frame_bytes: int = Field(
        default=1024 * 1024, ge=1024, description="Largest pose frame (close 1009 above)."
    )
    max_people: int = Field(default=16, ge=1, le=64, description="People in one pose frame.")
