"""The persona service's perception settings (section 4.3.3): persona-independent, so every
persona reads people the same way. Read from `PERSONA_*` variables."""

from __future__ import annotations

from pydantic import BaseModel, Field
from pydantic_settings import BaseSettings, SettingsConfigDict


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
