"""The persona service's wire contract: personas, infusion jobs, behaviour databases, sessions
and the pose-frame stream (docs/persona-stream-protocol.md). The cue and state spaces are in
`shared.models.persona`."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from shared.models.persona import Motion, Observation, RobotState

PersonaGroup = Literal["big_five", "character", "custom"]
PERSONA_NAME_PATTERN = r"^[a-z0-9][a-z0-9_-]{0,39}$"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


class PersonaCreate(_Strict):
    name: str = Field(
        pattern=PERSONA_NAME_PATTERN,
        description="Lower-case id (letters, digits, '-', '_'; at most 40); a built-in's "
        "name is a 409.",
    )
    title: str = Field(min_length=1, max_length=80, description="How the persona is called.")
    description: str = Field(
        min_length=3,
        max_length=600,
        description="The persona x_p in plain language, as the infuser's prompts read it.",
    )


class PersonaPublic(BaseModel):
    name: str = Field(description="Persona id.")
    title: str = Field(description="How the persona is called.")
    description: str = Field(description="The persona x_p the infuser's prompts read.")
    group: PersonaGroup = Field(description="Built-in Big-Five quadrant, character, or custom.")
    builtin: bool = Field(description="Built-in personas cannot be changed or deleted.")


class PersonasPublic(BaseModel):
    data: list[PersonaPublic] = Field(description="All personas, built-in first.")
    count: int = Field(description="len(data).")


InfusionStage = Literal[
    "motion_selection", "expression_integration", "initial_state", "transitions", "complete"
]
ChoiceMethod = Literal["logprob", "text"]


class InfusionRequest(_Strict):
    model: str | None = Field(
        default=None,
        max_length=200,
        description="LLM model id; the service's configured model (the embedded one) if omitted.",
    )
    restart: bool = Field(
        default=False,
        description="Start over instead of resuming the answers an earlier job of the same "
        "version already stored.",
    )


class InfusionJob(BaseModel):
    id: str = Field(description="Job id.")
    persona: str = Field(description="Persona being infused.")
    model: str = Field(description="LLM model the database is built with.")
    version: str = Field(description="Database version: persona text, model and prompts.")
    status: Literal["queued", "running", "done", "failed"] = Field(
        description="Jobs run one at a time; the others wait queued."
    )
    stage: InfusionStage = Field(description="Where the infuser is (section 4.3.2's steps).")
    done: int = Field(description="LLM answers obtained (stored, so a resumed job skips them).")
    total: int = Field(description="Answers the whole database needs (known after motions).")
    method: ChoiceMethod | None = Field(
        default=None,
        description="`logprob`: every answer scored among the legal labels; `text`: the "
        "server gave no logprobs, answers read from generated text.",
    )
    error: str | None = Field(default=None, description="Why it failed, naming the gap.")
    created_at: datetime = Field(description="When the job was created (UTC).")
    updated_at: datetime = Field(description="Last progress (UTC).")


class Transition(BaseModel):
    state: int = Field(description="Index into `states` of the current state s.")
    observation: int = Field(description="Index into the 72 observations (GET /observations).")
    next_state: int = Field(description="Index into `states` of s' (T(s'|s, o) = 1).")


class BehaviourDatabasePublic(BaseModel):
    persona: str = Field(description="Persona id.")
    model: str = Field(description="LLM model that wrote it.")
    version: str = Field(description="Database version.")
    method: ChoiceMethod = Field(description="How the answers were read.")
    motions: list[Motion] = Field(description="The motions selected for the persona (Eq. 4.1).")
    states: list[RobotState] = Field(description="Each selected motion with its face.")
    initial_state: int = Field(description="Index into `states` of s_0.")
    transitions: list[Transition] = Field(
        description="One per (state, observation) pair: len(states) x 72, complete."
    )
    created_at: datetime = Field(description="When it was completed (UTC).")


class ObservationsPublic(BaseModel):
    data: list[Observation] = Field(description="The 72 observations, in index order.")


class PersonaSessionCreate(_Strict):
    persona: str = Field(pattern=PERSONA_NAME_PATTERN, description="Persona to play.")
    version: str | None = Field(
        default=None,
        max_length=64,
        description="Database version; the newest complete one for the service's model if "
        "omitted. A persona with no complete database is a 409.",
    )
    drive_sim: bool = Field(
        default=False,
        description="Create a simulator session (task persona_stage) and drive its persona "
        "robot with every decision over the simulator's action stream.",
    )
    seed: int = Field(
        default=0, ge=0, le=2**31 - 1, description="The simulator session's seed (drive_sim)."
    )


class PersonaSessionPublic(BaseModel):
    id: str = Field(description="Session id.")
    persona: str = Field(description="Persona played.")
    version: str = Field(description="Database version played.")
    state: RobotState = Field(description="The robot's current state.")
    decisions: int = Field(description="State changes so far.")
    frames: int = Field(description="Pose frames read so far.")
    sim_session_id: str | None = Field(description="The driven simulator session, if any.")
    stream_path: str = Field(description="WebSocket path of the pose stream.")
    created_at: datetime = Field(description="When the session was created (UTC).")


class PersonaSessionsPublic(BaseModel):
    data: list[PersonaSessionPublic] = Field(description="Live sessions of this process.")
    count: int = Field(description="len(data).")


class PersonCues(BaseModel):
    cues: Observation = Field(description="The five cues o(p) (Table 4.1).")
    curiosity: float = Field(description="Phi(p), Eq. 4.4.")
    refined_curiosity: float = Field(description="Phi^r(p), Eq. 4.5.")
    heading_rad: float = Field(description="Bearing in the robot frame (0 ahead, + left).")
    distance_m: float = Field(description="Floor distance of the nose from the robot.")


class DecisionFrame(BaseModel):
    """Server -> client after every pose frame."""

    type: Literal["decision"] = "decision"
    seq: int = Field(description="The pose frame's seq.")
    t: float = Field(description="The pose frame's time (s).")
    person_of_interest: str | None = Field(description="Track id attended to; null if nobody.")
    people: dict[str, PersonCues] = Field(description="Every person in the frame, by track id.")
    state: RobotState = Field(description="s: motion and face shown now.")
    changed: bool = Field(description="A new state was taken from the database at this frame.")
    yaw_index: int = Field(description="Waist yaw variant 0..6.")
    yaw_rad: float = Field(description="theta_w = -pi/3 + pi * yaw_index / 9.")
    sim_tick: int | None = Field(default=None, description="The driven simulator's tick.")
