"""The controller's contract (VINE System 1, section 3.4.4): executions of a plan in a
simulator session, their events, the trained policies, and the openpi-compatible policy
stream's metadata."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

PolicyName = Literal["subgoal", "flat", "flat_blind"]
# The policies without subgoals: they take no plan and run until the episode ends.
FLAT_POLICIES: frozenset[str] = frozenset({"flat", "flat_blind"})
TaskName = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]{1,39}$")]
ExecutionStatus = Literal[
    "running", "completed", "success", "failure", "stalled", "aborted", "error"
]
# Every status but running: the execution has ended and the arm is held.
FINAL_EXECUTION_STATUSES: frozenset[str] = frozenset(
    {"completed", "success", "failure", "stalled", "aborted", "error"}
)


class ExecutionOptionsIn(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)

    kappa_done: float = Field(default=0.5, gt=0, lt=1, description="Advance when p_done >= it.")
    execute_steps: int = Field(
        default=8, ge=1, le=64, description="Actions of each chunk executed before the next query."
    )
    flow_steps: int = Field(default=10, ge=1, le=50, description="Euler steps (delta = 1/n).")
    samples: int = Field(default=1, ge=1, le=16, description="Chunks sampled per query.")
    noise_scale: float = Field(
        default=0.3,
        ge=0,
        le=2,
        description="sigma0 of the executed chunk's Gaussian start: 1 samples the learned "
        "distribution, lower draws nearer its mode (0: deterministic). The replanning "
        "monitor's samples keep std 1.",
    )
    seed: int = Field(
        default=0,
        ge=0,
        le=2**31 - 1,
        description="Seed of the flow's start noise (the same seed, scene and plan: the same run).",
    )
    replan: bool = Field(
        default=False,
        description="Uncertainty-triggered switch to the next best branch of the plan's tree "
        "(needs plan_id).",
    )
    max_edge_ticks: int = Field(
        default=400, ge=8, le=4000, description="An edge not done after this many ticks stalls."
    )
    min_edge_ticks: int = Field(
        default=0,
        ge=0,
        le=4000,
        description="p_done is not accepted before an edge has run this many ticks "
        "(at most max_edge_ticks).",
    )
    verify_done: bool = Field(
        default=True,
        description="Accept p_done only once the scene shows the edge's effects on its object "
        "as the next node predicts them (e.g. `gripper grasped x`); otherwise the edge goes on.",
    )
    record_video: bool = Field(
        default=False,
        description="Ask the simulator for a camera frame after every executed chunk "
        "(GET /executions/{id}/video.mp4).",
    )

    @model_validator(mode="after")
    def _edge_tick_bounds(self) -> ExecutionOptionsIn:
        if self.min_edge_ticks > self.max_edge_ticks:
            raise ValueError("min_edge_ticks is larger than max_edge_ticks")
        return self


class ExecutionCreate(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)

    session_id: str = Field(pattern=r"^[0-9a-f]{32}$", description="The simulator session.")
    task: TaskName = Field(description="Which trained policy (see GET /policies).")
    policy: PolicyName = Field(
        default="subgoal",
        description="subgoal: System 1 on the plan's edges; flat: the baseline without "
        "subgoals, which sees the instruction and the scene it starts in; flat_blind: its "
        "ablation that sees the instruction only.",
    )
    instruction: str = Field(min_length=1, max_length=300, description="What to do (l).")
    plan_id: str | None = Field(
        default=None, pattern=r"^[0-9a-f]{32}$", description="A plan of the planner service."
    )
    plan: list[Annotated[str, Field(max_length=8000)]] | None = Field(
        default=None,
        min_length=1,
        max_length=65,
        description="[n0, e0, n1, ..., nK] as the planner returns it (alternating scene-graph "
        "and edge texts, odd length). Exactly one of plan and plan_id for `subgoal`; neither "
        "for `flat` and `flat_blind`.",
    )
    options: ExecutionOptionsIn = Field(
        default_factory=ExecutionOptionsIn, description="How System 1 executes."
    )

    @model_validator(mode="after")
    def _plan_source(self) -> ExecutionCreate:
        given = (self.plan is not None) + (self.plan_id is not None)
        if self.policy in FLAT_POLICIES and given:
            raise ValueError(f"the {self.policy} policy takes no plan")
        if self.policy == "subgoal" and given != 1:
            raise ValueError("give exactly one of plan and plan_id")
        if self.plan is not None and len(self.plan) % 2 == 0:
            raise ValueError("plan alternates node and edge texts: its length is odd")
        if self.plan is not None and len(self.plan) < 3:
            raise ValueError("plan has no edge to execute")
        if self.options.replan and self.plan_id is None:
            raise ValueError("replanning switches branches of a plan tree: give plan_id")
        return self


class ExecutionPublic(BaseModel):
    id: str = Field(description="Execution id.")
    status: ExecutionStatus = Field(
        description="running; completed (every edge done, episode still running); success or "
        "failure (the episode ended); stalled (an edge never finished); aborted; error (the "
        "simulator link failed). The arm is held in every final state."
    )
    reason: str = Field(description="Why it ended (empty while running).")
    session_id: str = Field(description="The simulator session driven.")
    task: str = Field(description="The policy's task.")
    policy: PolicyName = Field(description="subgoal (System 1) or flat.")
    instruction: str = Field(description="The instruction.")
    edges: list[str] = Field(description="The edges to execute (after any replanning).")
    edges_done: list[str] = Field(description="Edges finished (p_done >= kappa_done).")
    current_edge: int | None = Field(description="Index into edges, None when finished.")
    ticks: int = Field(description="The session's tick at the last observation.")
    queries: int = Field(description="Chunks sampled.")
    replans: int = Field(description="Switches to another branch of the tree.")
    outcome: str = Field(description="The episode's outcome: running, success or failure.")
    query_ms_p50: float | None = Field(default=None, description="Chunk inference p50 (ms).")
    query_ms_p99: float | None = Field(default=None, description="Chunk inference p99 (ms).")
    created_at: datetime = Field(description="When it started.")
    finished_at: datetime | None = Field(default=None, description="When it ended.")
    events_path: str = Field(description="WebSocket of this execution's events.")


class PolicyPublic(BaseModel):
    task: str = Field(description="The task it was trained on.")
    policy: PolicyName = Field(description="subgoal (System 1) or flat (instruction only).")
    horizon: int = Field(description="H: actions per chunk.")
    metrics: dict[str, object] = Field(description="Training and held-out metrics.")


class PoliciesPublic(BaseModel):
    data: list[PolicyPublic] = Field(description="Every trained policy found.")
    count: int = Field(description="How many.")
