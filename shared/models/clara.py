"""CLARA's contract (sections 3.6-3.9): robot profiles, classification of a command as
clear, ambiguous or infeasible for a robot in a scene, and clarifying dialogue sessions."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

Label = Literal["clear", "ambiguous", "infeasible"]
Name = Annotated[str, Field(min_length=1, max_length=80)]
# Every sampled prompt repeats the scene, H times per decision: the budget bounds the work
# one request can put on the language model (SaGC's scenes are 150-300 characters).
SCENE_MAX_CHARS = 1500


def _unique(values: list[str], what: str) -> list[str]:
    cleaned = [v.strip() for v in values]
    if any(not v for v in cleaned):
        raise ValueError(f"{what} must not contain empty names")
    duplicates = sorted({v for v in cleaned if cleaned.count(v) > 1})
    if duplicates:
        raise ValueError(f"{what} lists duplicates: {', '.join(duplicates)}")
    return cleaned


class Scene(BaseModel):
    """What the robot perceives: names of objects, people and places, each list free of
    duplicates, all names together at most 1500 characters."""

    model_config = ConfigDict(extra="forbid", strict=True)

    objects: list[Name] = Field(min_length=1, max_length=64, description="Objects present.")
    people: list[Name] = Field(
        default_factory=list, max_length=32, description="People present, described."
    )
    floorplan: list[Name] = Field(
        default_factory=list, max_length=32, description="Rooms or places the robot knows."
    )

    @field_validator("objects")
    @classmethod
    def _objects(cls, v: list[str]) -> list[str]:
        return _unique(v, "objects")

    @field_validator("people")
    @classmethod
    def _people(cls, v: list[str]) -> list[str]:
        return _unique(v, "people")

    @field_validator("floorplan")
    @classmethod
    def _floorplan(cls, v: list[str]) -> list[str]:
        return _unique(v, "floorplan")

    @model_validator(mode="after")
    def _budget(self) -> Scene:
        size = sum(len(v) for v in (*self.objects, *self.people, *self.floorplan))
        if size > SCENE_MAX_CHARS:
            raise ValueError(
                f"the scene's names total {size} characters; at most {SCENE_MAX_CHARS}"
            )
        return self


class Demonstration(BaseModel):
    goal: Annotated[str, Field(min_length=1, max_length=300)] = Field(description="A goal.")
    scene: Scene = Field(description="The scene it was given in.")
    actions: list[Annotated[str, Field(max_length=120)]] = Field(
        min_length=1,
        max_length=20,
        description="`robot.<action>(<argument>)` lines, ending with `robot.done()`.",
    )


ArgumentType = Literal["object", "person", "place"]


class RobotProfileCreate(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)

    name: Annotated[str, Field(pattern=r"^[a-z][a-z0-9_-]{1,39}$")] = Field(
        description="Profile id."
    )
    type: Annotated[str, Field(min_length=1, max_length=60)] = Field(
        description="Robot type, e.g. `cooking robot`."
    )
    description: Annotated[str, Field(min_length=1, max_length=400)] = Field(
        description="What the robot is and can do, in one sentence (`I am a robot that ...`)."
    )
    actions: list[Annotated[str, Field(pattern=r"^[a-z_][a-z0-9_]{0,30}$")]] = Field(
        min_length=1, max_length=20, description="The action set, e.g. `grab`, `heat`."
    )
    demonstrations: list[Demonstration] = Field(
        min_length=2, max_length=40, description="Few-shot examples."
    )
    argument_types: dict[str, ArgumentType] = Field(
        default_factory=dict,
        max_length=20,
        description="What each action's argument must be in the scene: `object` (scene.objects), "
        "`person` (scene.people) or `place` (scene.floorplan); an action not listed takes any "
        "of them. A plan that grabs a person, for a robot whose `grab` takes objects, is not "
        "grounded.",
    )
    threshold: float | None = Field(
        default=None, ge=0, description="Uncertainty threshold; calibrate to set it."
    )

    @model_validator(mode="after")
    def _typed_actions_exist(self) -> RobotProfileCreate:
        unknown = sorted(set(self.argument_types) - set(self.actions))
        if unknown:
            raise ValueError(f"argument_types names actions not in actions: {', '.join(unknown)}")
        return self


class RobotProfilePublic(RobotProfileCreate):
    builtin: bool = Field(description="Shipped with the service (read-only).")
    calibration: dict[str, float] | None = Field(
        default=None, description="Percentile and sample count the threshold came from."
    )


class RobotProfilesPublic(BaseModel):
    data: list[RobotProfilePublic] = Field(description="Robot profiles.")
    count: int = Field(description="Number of profiles.")


class ClassifyRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)

    goal: Annotated[str, Field(min_length=1, max_length=500)] = Field(
        description="The user's command."
    )
    scene: Scene = Field(description="What the robot sees.")
    robot: Annotated[str, Field(min_length=1, max_length=40)] = Field(
        description="Robot profile name."
    )
    samples: int = Field(default=10, ge=1, le=32, description="H: context samples (1: none).")
    grounding: bool = Field(
        default=True,
        description="Check parsed actions and objects "
        "against the action set and the scene (our addition).",
    )
    grounded_text: bool = Field(
        default=True,
        description="Ask about the options the samples disagree on and explain infeasibility "
        "by what they reach for that the robot lacks (our addition); false: the language "
        "model's own question and reason, as in the seed.",
    )
    seed: int | None = Field(default=None, ge=0, le=2**31 - 1, description="Reproducible sampling.")
    session: bool = Field(default=True, description="Open a dialogue session if ambiguous.")


class ParsedAction(BaseModel):
    action: str = Field(description="Action name.")
    argument: str = Field(description="Its argument (an object, person or place).")


class SamplePublic(BaseModel):
    text: str = Field(description="What the LLM generated.")
    actions: list[ParsedAction] = Field(description="Actions parsed from it.")
    parse_error: str | None = Field(default=None, description="Why it did not parse.")
    grounded: bool = Field(
        description="Every action is in the set and every argument in the scene."
    )


class ClassifyResponse(BaseModel):
    label: Label = Field(description="clear, ambiguous or infeasible.")
    sigma: float = Field(description="Uncertainty (Eq. 3.5).")
    threshold: float = Field(description="The robot's threshold.")
    samples: list[SamplePublic] = Field(description="Every sampled generation.")
    unparseable: int = Field(description="Samples that did not parse (counted, not dropped).")
    plan: list[str] | None = Field(default=None, description="The action plan, if clear.")
    feasibility: str | None = Field(default=None, description="The yes/no answer, if asked.")
    explanation: str | None = Field(default=None, description="Why it is uncertain.")
    question: str | None = Field(default=None, description="What to ask the user.")
    options: list[str] = Field(
        default_factory=list,
        description="The scene's entities the question offers, most sampled first, when it "
        "is read off the samples' disagreement (empty for the model's own question): an app "
        "can show them as choices and send the one picked as the answer.",
    )
    answered_option: str | None = Field(
        default=None,
        description="In a dialogue: the offered option the last answer named, when this "
        "decision was read off the earlier samples that chose it instead of sampling again "
        "(`samples` are then those samples).",
    )
    session_id: str | None = Field(default=None, description="Dialogue session, if opened.")
    timing_ms: dict[str, float] = Field(description="Time spent per stage.")


class AnswerRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)

    answer: Annotated[str, Field(min_length=1, max_length=500)] = Field(
        description="The user's answer to the last question."
    )


class DialogueTurn(BaseModel):
    question: str = Field(description="What the robot asked.")
    answer: str | None = Field(default=None, description="What the user answered.")


class DialoguePublic(BaseModel):
    id: str = Field(description="Session id.")
    robot: str = Field(description="Robot profile.")
    goal: str = Field(description="The original command.")
    status: Literal["open", "clear", "infeasible", "gave_up"] = Field(
        description="`open` while waiting for an answer."
    )
    turns: list[DialogueTurn] = Field(description="Questions and answers so far.")
    last: ClassifyResponse = Field(description="The latest classification.")


class CalibrationExample(BaseModel):
    goal: Annotated[str, Field(min_length=1, max_length=500)] = Field(
        description="A clear command."
    )
    scene: Scene = Field(description="Its scene.")


class CalibrateRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)

    examples: list[CalibrationExample] = Field(
        min_length=3, max_length=200, description="Clear commands for this robot."
    )
    percentile: float = Field(
        default=80.0, gt=0, lt=100, description="Threshold = this percentile of their sigma."
    )
    samples: int = Field(default=10, ge=2, le=32, description="H per example.")


class CalibrateResponse(BaseModel):
    robot: str = Field(description="Robot profile calibrated.")
    threshold: float = Field(description="New threshold.")
    percentile: float = Field(description="Percentile used.")
    sigmas: list[float] = Field(description="Sigma of every example.")


class CalibrationJob(BaseModel):
    id: str = Field(description="Job id.")
    robot: str = Field(description="Robot profile being calibrated.")
    status: Literal["queued", "running", "done", "failed"] = Field(
        description="Job state: jobs run one at a time, the others wait queued."
    )
    done: int = Field(description="Examples processed.")
    total: int = Field(description="Examples to process.")
    result: CalibrateResponse | None = Field(default=None, description="When done.")
    error: str | None = Field(default=None, description="Why it failed.")
