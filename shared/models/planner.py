"""The planner's contract (VINE System 2, section 3.4.3, Algorithm 1): a plan request for an
instruction in a scene graph, and the plan with the whole search tree that produced it."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Variant = Literal["chain", "tree", "full"]
TaskName = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]{1,39}$")]


class SearchParamsIn(BaseModel):
    """Algorithm 1's knobs. Bounded so one request stays a few seconds of CPU."""

    model_config = ConfigDict(extra="forbid", strict=True)

    beam: int = Field(
        default=3, ge=1, le=8, description="B: frontier nodes expanded each iteration."
    )
    proposals: int = Field(default=3, ge=1, le=8, description="k: edges proposed per node.")
    alpha: float = Field(
        default=0.5, ge=0, le=1, description="S = alpha * Q(parent) + (1 - alpha) * P(e | n)."
    )
    iterations: int = Field(default=8, ge=1, le=32, description="T: search iterations.")
    max_depth: int = Field(default=16, ge=1, le=24, description="Deepest plan considered.")
    fill: bool = Field(
        default=True,
        description="When none of a node's beam proposals passes the consistency filter, "
        "propose the k most probable edges the filter allows there (each scored by the LM) "
        "instead of ending the branch.",
    )
    effects: Literal["repair", "fail", "prune", "off"] = Field(
        default="repair",
        description="A predicted child that misses its edge's learned effects (e.g. no "
        "`x inside y` after `insert(x, y)`, x written away from where inserts leave it, "
        "another object moved, a line of no learned form): repair rewrites it to hold "
        "them (the changed "
        "lines are the node's `corrected`), fail reads it as a failure (V = 0, not "
        "expanded), prune drops it, off keeps it as predicted.",
    )
    selection: Literal["q", "weakest"] = Field(
        default="q",
        description="The leaf the plan is traced from. q: Algorithm 1 line 8, the leaf with "
        "the highest Q (its own V). weakest: the leaf whose path's least node value (V; "
        "LM confidence for the tree variant) is highest, so a plan through a node the value "
        "reads as doomed loses to one without. The search and its tree are the same.",
    )


class PlanRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)

    instruction: str = Field(min_length=1, max_length=300, description="What to do.")
    task: TaskName = Field(description="Which trained planner (see GET /planners).")
    variant: Variant = Field(
        default="full",
        description="chain: greedy, no failure data; tree: search scored by LM confidence; "
        "full: search with the failure-aware value.",
    )
    scene_graph: str | None = Field(
        default=None,
        min_length=1,
        max_length=8000,
        description="The current scene graph in its text form (GET /v1/sim/sessions/{id}/"
        "scene-graph `text`). Exactly one of scene_graph and session_id.",
    )
    session_id: str | None = Field(
        default=None,
        pattern=r"^[0-9a-f]{32}$",
        description="A simulator session: its scene graph is read from the simulator.",
    )
    search: SearchParamsIn = Field(default_factory=SearchParamsIn, description="Algorithm 1.")

    @model_validator(mode="after")
    def _one_scene(self) -> PlanRequest:
        if (self.scene_graph is None) == (self.session_id is None):
            raise ValueError("give exactly one of scene_graph and session_id")
        return self


class TreeNodePublic(BaseModel):
    id: int = Field(description="Node id (0 is the root: the scene the plan starts from).")
    parent: int | None = Field(description="Parent node id.")
    depth: int = Field(description="Edges from the root.")
    scene: str = Field(description="The node: a scene graph (predicted below the root).")
    value: float = Field(description="V(n): the value head's probability of success.")
    visits: int = Field(description="N(n).")
    q: float = Field(description="Q(n) = W(n) / N(n), backed up from the leaves.")
    terminal: bool = Field(description="Reached through <done>: the goal is reached.")
    dead_end: bool = Field(
        description="Not expanded further: no proposal passed the consistency filter, every "
        "child was pruned, or the node was read as a failure (search.effects)."
    )
    effects_missed: list[str] = Field(
        default_factory=list,
        description="Where the world model's prediction of this node missed its edge's "
        "learned effects, e.g. `missing 'small charger inside strip socket 0'`, `moved "
        "'round charger' to (128, 60), learned (148, 49) within 10 px`, `unreadable "
        "'rectangular charger'`.",
    )
    corrected: list[str] = Field(
        default_factory=list,
        description="`- line` / `+ line`: what search.effects=repair changed in the world "
        "model's prediction of this node.",
    )
    rank: int | None = Field(
        default=None,
        description="A leaf's place in search.selection's order of all leaves (0: the plan's "
        "leaf); null inside the tree. Replanning switches to the best-ranked leaf left below "
        "the node where it trips.",
    )


class TreeEdgePublic(BaseModel):
    parent: int = Field(description="From node.")
    child: int = Field(description="To node.")
    text: str = Field(description="The subgoal, e.g. `grasp(plug)`.")
    probability: float = Field(description="P(e | n_parent) from the language-model head.")
    score: float = Field(description="S(n_parent, e).")
    source: Literal["beam", "grammar"] = Field(
        default="beam",
        description="beam: proposed by the LM's beam search; grammar: a consistent edge the "
        "beam missed, scored by the LM (search.fill).",
    )


class RejectedEdgePublic(BaseModel):
    parent: int = Field(description="Node it was proposed from.")
    text: str = Field(description="The proposal.")
    probability: float = Field(description="P(e | n_parent).")
    reason: str = Field(description="Why the syntactic or scene-graph check refused it.")


class PlanTreePublic(BaseModel):
    nodes: list[TreeNodePublic] = Field(description="Every node searched.")
    edges: list[TreeEdgePublic] = Field(description="Every edge expanded.")
    rejected: list[RejectedEdgePublic] = Field(description="Proposals the filter refused.")
    iterations: int = Field(description="Iterations run (fewer than T when nothing was left).")


class PlanPublic(BaseModel):
    id: str = Field(description="Plan id (GET /plans/{id}, /plans/{id}/tree.svg).")
    task: str = Field(description="Planner used.")
    variant: Variant = Field(description="Variant used.")
    instruction: str = Field(description="The instruction.")
    plan: list[str] = Field(description="Node, edge, node, ..., node: the selected path.")
    edges: list[str] = Field(description="The plan's subgoals in order (what System 1 runs).")
    complete: bool = Field(description="The path ends with <done> (the goal is reached).")
    value: float = Field(description="Q of the chosen leaf.")
    search: SearchParamsIn = Field(description="Parameters the search ran with.")
    tree: PlanTreePublic = Field(description="The whole search tree.")
    timing_ms: dict[str, float] = Field(description="Time per stage.")


class PlannerPublic(BaseModel):
    task: str = Field(description="Task the planner was trained on.")
    variant: Variant = Field(description="Training variant.")
    backbone: str = Field(
        default="tiny",
        description="tiny (trained from scratch) or pretrained-lora (a pretrained causal LM "
        "with LoRA adapters).",
    )
    parameters: int | None = Field(
        description="Trained parameters (pretrained-lora: adapters, embeddings and heads)."
    )
    metrics: dict[str, object] = Field(description="Training and held-out metrics (manifest).")


class PlannersPublic(BaseModel):
    data: list[PlannerPublic] = Field(description="Trained planners found.")
    count: int = Field(description="How many.")
