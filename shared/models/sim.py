"""The simulator's contract: tasks and configs, sessions, observations and the frames of
the WebSocket action stream (docs/sim-stream-protocol.md). Stream frames travel as msgpack
(arrays in the msgpack-numpy encoding) or as JSON text with arrays as nested lists; these
models describe both."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from shared.models.common import MAX_WIRE_INT

Status = Literal["running", "success", "failure"]
Vector = list[float]


# Where a scene graph's boxes come from: the segmentation render, or the 3D state projected.
SceneBoxes = Literal["segmentation", "projection"]


class ConfigPublic(BaseModel):
    name: str = Field(description="Config id, unique within its task.")
    split: str = Field(description="`seen`, or the unseen split it belongs to.")
    instruction: str = Field(description="The language instruction of this config.")


class TaskPublic(BaseModel):
    name: str = Field(description="Task id (registry name).")
    description: str = Field(description="What the task is and how it ends.")
    robot: str = Field(description="Robot model the task runs.")
    action_dim: int = Field(
        description="Action size: joint targets, then the last channel (the gripper of a "
        "manipulator, the face of the persona robot)."
    )
    action_names: list[str] = Field(description="Name of each action component.")
    control_hz: float = Field(description="Control ticks per second.")
    max_ticks: int = Field(description="Ticks after which an episode fails by timeout.")
    splits: list[str] = Field(description="Splits the configs fall into.")
    configs: list[ConfigPublic] = Field(description="Every config of the task.")


class TasksPublic(BaseModel):
    data: list[TaskPublic] = Field(description="Registered tasks.")
    count: int = Field(description="Number of tasks.")


class SessionCreate(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)

    task: str = Field(
        min_length=1,
        max_length=64,
        description="Task name, one of GET /tasks (plug_insertion, drawer_packing, tabletop); "
        "another is a 422 naming body.task and listing the known ones.",
    )
    config: str | None = Field(
        default=None,
        min_length=1,
        max_length=64,
        description="Config name of the task (GET /tasks); the task's first seen config if "
        "omitted; another is a 422 naming body.config and listing the task's configs.",
    )
    seed: int = Field(default=0, ge=0, le=2**31 - 1, description="Seeds object placements.")
    paced: bool = Field(
        default=False, description="Real time (20 Hz wall clock) or as fast as physics runs."
    )


class SessionReset(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)

    seed: int | None = Field(
        default=None, ge=0, le=2**31 - 1, description="New seed; the session's seed if omitted."
    )
    config: str | None = Field(
        default=None,
        max_length=64,
        description="New config of the same task; unchanged if omitted.",
    )


class OutcomePublic(BaseModel):
    status: Status = Field(description="`running` until the episode enters G or F.")
    reason: str = Field(description="Why it ended (empty while running).")
    tick: int = Field(description="Control tick of the outcome.")


class ObjectPose(BaseModel):
    position: Annotated[Vector, Field(min_length=3, max_length=3)] = Field(
        description="World position (m)."
    )
    quaternion: Annotated[Vector, Field(min_length=4, max_length=4)] = Field(
        description="World orientation (w, x, y, z)."
    )


class ObservationPublic(BaseModel):
    tick: int = Field(description="Control ticks since reset.")
    time_s: float = Field(description="Simulated time since reset (s).")
    qpos: Vector = Field(description="Arm joint positions (rad).")
    qvel: Vector = Field(description="Arm joint velocities (rad/s).")
    gripper: float = Field(description="Last gripper command, 0 open to 1 closed.")
    gripper_opening: float = Field(description="Measured finger gap (m).")
    eef_pos: Vector = Field(description="End-effector position (m).")
    objects: dict[str, ObjectPose] = Field(description="Pose of every task object by name.")
    arm_target: Vector = Field(description="Joint targets being tracked (after limits).")
    clamped: bool = Field(description="The last action was clamped to the joint limits.")
    rate_limited: bool = Field(description="The last action exceeded a joint velocity limit.")
    outcome: OutcomePublic = Field(description="Episode outcome so far.")
    face: str | None = Field(
        default=None, description="persona_stage only: the facial expression shown."
    )
    people: list[str] | None = Field(
        default=None, description="persona_stage only: track ids of the people shown."
    )


class SessionPublic(BaseModel):
    id: str = Field(description="Session id.")
    task: str = Field(description="Task name.")
    config: ConfigPublic = Field(description="The session's config.")
    seed: int = Field(description="Seed of the current episode.")
    paced: bool = Field(description="Real-time pacing of the action stream.")
    tick: int = Field(description="Control ticks since reset.")
    outcome: OutcomePublic = Field(description="Episode outcome so far.")
    streaming: bool = Field(description="Whether a stream client is connected.")
    created_at: datetime = Field(description="When the session was created (UTC).")
    stream_path: str = Field(description="WebSocket path of the action stream.")


class SessionsPublic(BaseModel):
    data: list[SessionPublic] = Field(description="Sessions held by this simulator.")
    count: int = Field(description="Number of sessions.")


class StreamMetadata(BaseModel):
    """First frame the server sends on every stream connection."""

    type: Literal["metadata"] = "metadata"
    protocol: str = Field(description="Protocol id and version, `hri-sim-stream/1`.")
    session_id: str = Field(description="The session streamed.")
    task: str = Field(description="Task name.")
    config: str = Field(description="Config name.")
    instruction: str = Field(description="Language instruction.")
    action_dim: int = Field(description="D: size of one action.")
    action_names: list[str] = Field(description="Name of each action component.")
    action_low: Vector = Field(description="Lower limit of each component (clamped below).")
    action_high: Vector = Field(description="Upper limit of each component (clamped above).")
    velocity_limit: Vector = Field(
        description="Velocity limit per action channel (rad/s for joints)."
    )
    control_hz: float = Field(description="Control rate: one action per tick.")
    physics_timestep: float = Field(description="MuJoCo timestep (s).")
    substeps: int = Field(description="Physics steps per control tick.")
    max_chunk: int = Field(description="Most actions one frame may carry.")
    watchdog_s: float = Field(description="Silence after which the arm is held in place.")
    paced: bool = Field(description="Whether ticks run in real time.")
    tick: int = Field(description="Current tick (a reconnect resumes here).")
    last_seq: int = Field(description="Highest seq executed so far; -1 if none.")
    restored: bool = Field(
        default=False,
        description="The simulator restarted and resumed this session at its last checkpoint "
        "(`tick`, `last_seq`, taken every SIM_CHECKPOINT_EVERY_TICKS ticks): commands "
        "acknowledged after `last_seq` were lost, with their ticks; send again from "
        "`last_seq + 1`. The episode log holds every tick up to `tick`.",
    )
    observation_keys: list[str] = Field(description="Keys of `obs` in observation frames.")
    obs: ObservationPublic | None = Field(
        default=None,
        description="The state the first command acts on (no need for GET .../state first).",
    )


class StreamCommand(BaseModel):
    """A client frame: one action or a chunk of actions, executed tick by tick."""

    seq: int = Field(ge=0, le=MAX_WIRE_INT, description="Strictly increasing per session.")
    action: Vector | None = Field(default=None, description="One action of D values.")
    actions: list[Vector] | None = Field(default=None, description="H actions, H x D.")
    render: Literal["scene", "wrist"] | None = Field(
        default=None, description="Attach a JPEG frame from this camera to the reply."
    )


class StreamObservation(BaseModel):
    """The server's reply to a command, after executing it."""

    type: Literal["observation"] = "observation"
    seq: int = Field(description="The command answered.")
    executed: int = Field(description="Actions executed (fewer if the episode ended).")
    obs: ObservationPublic = Field(description="State after the last executed action.")
    image: bytes | None = Field(default=None, description="JPEG bytes, when requested.")
    server_timing: dict[str, float] = Field(description="`step_ms`, `total_ms`.")


class StreamHold(BaseModel):
    """Sent when the watchdog holds the arm after the client went silent."""

    type: Literal["hold"] = "hold"
    reason: str = Field(description="Why the arm is held.")
    tick: int = Field(description="Tick at which the hold started.")


class SceneNodePublic(BaseModel):
    name: str = Field(description="Semantic name, e.g. `small charger`, `strip socket 0`.")
    kind: Literal["gripper", "object", "fixture"] = Field(description="What the node is.")
    center: list[int] = Field(description="Pixel (u, v) in the third-person image.")
    box: list[int] | None = Field(default=None, description="x0, y0, x1, y1 of the visible pixels.")
    visible: bool = Field(description="False when the object is fully occluded.")
    state: str | None = Field(default=None, description="Gripper `open` or `closed`.")


class SceneRelationPublic(BaseModel):
    subject: str = Field(description="Node name.")
    predicate: str = Field(description="on, inside, left_of, blocking, grasped.")
    object: str = Field(description="Node name (or `table`).")


class SceneGraphPublic(BaseModel):
    camera: str = Field(description="Camera the graph is drawn in.")
    width: int = Field(description="Image width (px).")
    height: int = Field(description="Image height (px).")
    box_source: Literal["segmentation", "projection"] = Field(
        description="Boxes from the segmentation render or projected from the 3D state."
    )
    nodes: list[SceneNodePublic] = Field(description="Gripper, objects and fixtures.")
    relations: list[SceneRelationPublic] = Field(description="Facts between nodes.")
    text: str = Field(description="The stable text form a language model reads.")
    tick: int = Field(description="Tick the graph describes.")
