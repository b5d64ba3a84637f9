"""The verbal chain's contract (`POST /v1/interactions` at the gateway): a command for the
arm goes through CLARA; a clear one is planned (VINE System 2) and executed (System 1) in a
simulator session, and the outcome, the plan tree and the execution's video come back."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

TaskName = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]{1,39}$")]


class InteractionCreate(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)

    command: str = Field(min_length=1, max_length=300, description="What the user says.")
    task: TaskName = Field(
        default="plug_insertion",
        description="The simulator task (scene) the arm is in, one of GET /v1/sim/tasks; "
        "another is a 422 naming body.task.",
    )
    config: str | None = Field(
        default=None,
        min_length=1,
        max_length=64,
        description="The task's config (default: its first); another is a 422 naming body.config.",
    )
    seed: int = Field(default=0, ge=0, le=2**31 - 1, description="Episode seed.")
    robot: str | None = Field(
        default=None,
        min_length=1,
        max_length=40,
        description="CLARA robot profile (GET /v1/clara/robots); default: the built-in profile "
        "named after the task (plug_insertion, drawer_packing, tabletop), which describes the "
        "arm and the skills it has in that task.",
    )
    variant: Literal["chain", "tree", "full"] = Field(default="full", description="Planner.")
    samples: int = Field(default=10, ge=1, le=32, description="CLARA's H.")
    replan: bool = Field(default=False, description="Uncertainty-triggered replanning.")
    wait_s: float = Field(
        default=300.0, ge=0, le=900, description="How long to wait for the execution to end."
    )


class InteractionPublic(BaseModel):
    id: str = Field(description="Interaction id.")
    status: Literal["executed", "running", "needs_clarification", "refused", "failed"] = Field(
        description="executed: the execution ended (see execution.status); running: still "
        "going after wait_s; needs_clarification: CLARA asks a question; refused: infeasible; "
        "failed: a step failed (see error)."
    )
    command: str = Field(description="The command.")
    session_id: str = Field(description="The simulator session.")
    decision: dict[str, Any] = Field(description="CLARA's classification.")
    plan: dict[str, Any] | None = Field(
        default=None, description="The planner's plan with its tree (clear commands)."
    )
    tree_svg_path: str | None = Field(default=None, description="The plan tree, drawn.")
    execution: dict[str, Any] | None = Field(default=None, description="The execution.")
    video_path: str | None = Field(default=None, description="The execution's video (mp4).")
    error: str | None = Field(default=None, description="What failed, when status is failed.")
    timing_ms: dict[str, float] = Field(description="Time per stage.")
