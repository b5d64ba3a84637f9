"""What the policy sees, as fixed-size float vectors.

State (the robot and the objects, section 3.4.4's "robot state"): 7 joint positions, the
gripper command, the finger gap, and up to `max_objects` object poses (xyz + wxyz) each with
a presence flag, and the ticks since the active edge began (the phase of a motion: a
minimum-jerk move barely moves in its first ticks, so from positions alone a policy that
has just started looks like one that has not, and keeps starting over). The joint targets
being tracked are not a feature (the lag behind them is a
shortcut a cloned policy leans on and then drifts with in closed loop); they are the
reference the chunk's offsets are decoded against.

With `eef_relative` (the default), the state also holds the end effector's position, each
object's position relative to it, the position relative to it of the object the edge is
about (its first argument, matched at the edge's start through the scene camera:
camera.py), and of the points its second argument is at and its object should end up at
(from the scene graphs' pixel centres, back-projected), all in cm. A grasp or an insertion
must land within millimetres; from joints and absolute object poses alone the network has
to learn the arm's kinematics and which slot a name refers to well enough to see a 5 mm
miss, and closed-loop probes without these missed grasps by centimetres, at times aiming
at the wrong charger (docs/controller.md). With `fine_offsets` (the default) those three
offsets come again clipped to +-FINE_CM, a fine scale for the last millimetres.

Conditioning: the instruction, plus for System 1 the active edge e_k and the predicted next
node n_{k+1}, encoded as hashed words of the edge and, from the scene graphs, the pixel
centres of the edge's arguments now (the node the edge starts from) and of its first
argument in the next node (where the manipulated object should end up).

Two conditioning modes (a registry, not an if-chain): `subgoal` is System 1; `instruction`
is the flat baseline, which gets the instruction only and zeros where the subgoal would be.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from services.controller.engine.subgoal_text import hashed_words
from shared.scene_text import node_centers, read_subgoal

ARM_JOINTS = 7
ACTION_DIM = 8  # 7 joint targets + gripper
# The fine copies of the edge's offsets saturate here (cm). Normalised by their spread over
# a dataset the raw offsets span tens of cm, so the few millimetres an insertion has to
# get right are a hundredth of a unit; clipped to +-2 cm, the same millimetres are a tenth.
FINE_CM = 2.0


@dataclass(frozen=True)
class FeatureSpec:
    max_objects: int = 3
    instruction_dim: int = 32
    edge_dim: int = 64
    image_width: int = 320  # the scene graph's image, for normalising pixel centres
    image_height: int = 240
    conditioning: str = "subgoal"
    eef_relative: bool = True
    fine_offsets: bool = True  # with eef_relative: the edge's offsets again, clipped fine
    # The flat policy's view of the scene (with eef_relative): the fixtures of the scene
    # graph it starts from (sockets, dock, drawer: camera.py's scene_geometry) as offsets
    # from the gripper with a presence flag and a fine copy, and fine copies of every
    # object's offset, the edge-free counterpart of System 1's edge geometry. 0: none.
    scene_points: int = 0
    # Per edge verb, the mean offset (m, xyz) from the goal point back-projected onto the
    # table plane to where the edge's object ended up in the training demonstrations
    # (dataset.fit_goal_shifts), added to every goal point of that verb. An object that
    # ends up above the table (a can on a drawer's floor, a charger held aloft) back-projects
    # several cm beyond itself along the camera's ray; left in, that bias is many times
    # FINE_CM, and the fine copy of the goal offset is saturated exactly where it should
    # guide the last centimetres. Empty: uncorrected (checkpoints from before it).
    goal_shifts: tuple[tuple[str, float, float, float], ...] = ()
    # Per edge verb, the height (m) of the plane its goal points are back-projected onto
    # (dataset.fit_goal_planes; the shifts above are then fitted on that plane). The bias of
    # a point back-projected onto the wrong plane grows with its distance from the camera,
    # so no one shift removes it: a grasped object ends up in the air (about 0.2 m), a can
    # on a drawer's floor near 0.08 m. Empty: every goal point on the table plane.
    goal_planes: tuple[tuple[str, float], ...] = ()
    # The edge's progress is seen up to this many ticks, constant after. Early on it tells
    # a move that has just begun (and barely moves yet) from one that has not; later, a
    # policy that sees the clock lowers and lets go when the demonstrations did, above its
    # goal or not (drawer packing's cans set down on the drawer's wall after a slow carry).
    # Capped at 24 ticks there, the puts hovered instead: the clock is what starts the
    # demonstrations' descents (docs/controller.md). 400: as every checkpoint was trained.
    progress_cap: int = 400

    def __post_init__(self) -> None:
        if self.conditioning not in CONDITIONINGS:
            known = ", ".join(sorted(CONDITIONINGS))
            raise ValueError(f"unknown conditioning {self.conditioning!r}; known: {known}")
        if self.scene_points and not self.eef_relative:
            raise ValueError("scene points are offsets from the gripper: they need eef_relative")

    @property
    def state_dim(self) -> int:
        relative = 3 + 3 * self.max_objects + 3 * 4 if self.eef_relative else 0
        fine = 3 * 3 if self.eef_relative and self.fine_offsets else 0
        return ARM_JOINTS + 3 + self.max_objects * 8 + relative + fine + self.scene_dim

    @property
    def scene_dim(self) -> int:
        """The scene block's size: per point offset, presence and fine offset; per object a
        fine offset."""
        return 7 * self.scene_points + 3 * self.max_objects if self.scene_points else 0

    @property
    def progress_index(self) -> int:
        """Where the edge's progress (ticks since it began) sits in the state vector."""
        return ARM_JOINTS + 2

    @property
    def condition_dim(self) -> int:
        return self.instruction_dim + self.edge_dim + 3 * 3 + 3

    def goal_shift(self, verb: str) -> np.ndarray | None:
        """The goal-point correction of edges of `verb` (m), None where there is none."""
        for name, *offset in self.goal_shifts:
            if name == verb:
                return np.asarray(offset, dtype=np.float32)
        return None

    def goal_plane(self, verb: str) -> float:
        """The height (m) the goal points of edges of `verb` are back-projected onto."""
        return dict(self.goal_planes).get(verb, 0.0)

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> FeatureSpec:
        # checkpoints from before a feature existed were trained without it
        fields = {"eef_relative": False, "fine_offsets": False, **data}
        fields["goal_shifts"] = tuple(
            (str(v), float(x), float(y), float(z)) for v, x, y, z in fields.get("goal_shifts", ())
        )
        fields["goal_planes"] = tuple((str(v), float(z)) for v, z in fields.get("goal_planes", ()))
        return cls(**fields)


@dataclass(frozen=True)
class RobotState:
    """One observation, in the order of the task's objects."""

    qpos: np.ndarray  # (7,)
    gripper: float  # last gripper command, 0 open .. 1 closed
    opening: float  # finger gap (m)
    objects: Sequence[np.ndarray]  # each (7,): xyz, wxyz
    arm_target: np.ndarray | None = None  # (7,) the targets being tracked; None: = qpos
    edge_ticks: int = 0  # control ticks since the active edge (flat: the episode) began
    eef: np.ndarray | None = None  # (3,) end-effector position (m); None: not measured
    argument_object: int | None = None  # the slot the active edge's first argument names
    # The active edge's second argument and its object's goal, as world points (camera.py)
    second_point: np.ndarray | None = None
    goal_point: np.ndarray | None = None
    # The scene's fixtures as world points (camera.py's scene_geometry), for a policy with
    # FeatureSpec.scene_points; None for an empty slot
    scene_points: tuple[np.ndarray | None, ...] = ()

    @property
    def target(self) -> np.ndarray:
        """The reference chunks are relative to: the tracked targets (the joints if unknown)."""
        return self.qpos if self.arm_target is None else self.arm_target

    @classmethod
    def from_observation(cls, obs: dict[str, Any]) -> RobotState:
        """From the simulator's observation (stream or REST form)."""
        objects = []
        for pose in obs["objects"].values():
            if isinstance(pose, dict):
                pose = [*pose["position"], *pose["quaternion"]]
            objects.append(np.asarray(pose, dtype=np.float32))
        target = obs.get("arm_target")
        eef = obs.get("eef_pos")
        return cls(
            qpos=np.asarray(obs["qpos"], dtype=np.float32),
            gripper=float(obs["gripper"]),
            opening=float(obs["gripper_opening"]),
            objects=objects,
            arm_target=None if target is None else np.asarray(target, dtype=np.float32),
            eef=None if eef is None else np.asarray(eef, dtype=np.float32),
        )


@dataclass(frozen=True)
class Condition:
    instruction: str
    edge: str = ""
    node: str = ""  # the scene-graph text where the edge starts
    next_node: str = ""  # the planner's predicted scene after the edge


def encode_state(spec: FeatureSpec, state: RobotState) -> np.ndarray:
    out = np.zeros(spec.state_dim, dtype=np.float32)
    out[:ARM_JOINTS] = state.qpos[:ARM_JOINTS]
    base = ARM_JOINTS
    out[base] = state.gripper
    out[base + 1] = state.opening * 10.0  # ~0..0.8, the scale of the others
    out[base + 2] = min(state.edge_ticks, spec.progress_cap) / 100.0
    for i, pose in enumerate(list(state.objects)[: spec.max_objects]):
        start = base + 3 + 8 * i
        out[start : start + 7] = pose[:7]
        out[start + 7] = 1.0
    if spec.eef_relative:
        if state.eef is None:
            raise ValueError("this policy needs the end-effector position (eef)")
        base = ARM_JOINTS + 3 + 8 * spec.max_objects
        out[base : base + 3] = state.eef
        for i, pose in enumerate(list(state.objects)[: spec.max_objects]):
            start = base + 3 + 3 * i
            out[start : start + 3] = (np.asarray(pose[:3]) - state.eef) * 100.0  # cm
        slot = state.argument_object
        objects = list(state.objects)
        start = base + 3 + 3 * spec.max_objects
        if slot is not None and 0 <= slot < min(len(objects), spec.max_objects):
            out[start : start + 3] = (np.asarray(objects[slot][:3]) - state.eef) * 100.0
            out[start + 3] = 1.0
        for k, point in enumerate((state.second_point, state.goal_point)):
            if point is not None:
                at = start + 4 * (k + 1)
                out[at : at + 3] = (np.asarray(point[:3]) - state.eef) * 100.0
                out[at + 3] = 1.0
        if spec.fine_offsets:
            fine = start + 12
            for k in range(3):  # argument object, second point, goal point (0 if absent)
                offset = out[start + 4 * k : start + 4 * k + 3]
                out[fine + 3 * k : fine + 3 * k + 3] = np.clip(offset, -FINE_CM, FINE_CM)
        if spec.scene_points:
            _encode_scene(spec, state, out, spec.state_dim - spec.scene_dim)
    return out


def _encode_scene(spec: FeatureSpec, state: RobotState, out: np.ndarray, start: int) -> None:
    """The scene block at `start`: each fixture's offset from the gripper (cm), presence and
    fine copy, then every object's fine offset (their coarse ones are in the state above)."""
    assert state.eef is not None  # encode_state checked it
    for k, point in enumerate(list(state.scene_points)[: spec.scene_points]):
        if point is None:
            continue
        at = start + 7 * k
        offset = (np.asarray(point[:3]) - state.eef) * 100.0
        out[at : at + 3] = offset
        out[at + 3] = 1.0
        out[at + 4 : at + 7] = np.clip(offset, -FINE_CM, FINE_CM)
    at = start + 7 * spec.scene_points
    for i, pose in enumerate(list(state.objects)[: spec.max_objects]):
        offset = (np.asarray(pose[:3]) - state.eef) * 100.0
        out[at + 3 * i : at + 3 * i + 3] = np.clip(offset, -FINE_CM, FINE_CM)


def _center(
    spec: FeatureSpec, centers: dict[str, tuple[int, int]], name: str | None
) -> list[float]:
    if name is None or name not in centers:
        return [0.0, 0.0, 0.0]
    u, v = centers[name]
    return [u / spec.image_width, v / spec.image_height, 1.0]


def _subgoal(spec: FeatureSpec, condition: Condition) -> np.ndarray:
    subgoal = read_subgoal(condition.edge)
    now, after = node_centers(condition.node), node_centers(condition.next_node)
    first = subgoal.args[0] if subgoal.args else None
    second = subgoal.args[1] if len(subgoal.args) > 1 else None
    gripper = _center(spec, now, "gripper")
    return np.concatenate(
        [
            hashed_words(condition.instruction, spec.instruction_dim),
            hashed_words(condition.edge, spec.edge_dim),
            _center(spec, now, first),
            _center(spec, now, second),
            _center(spec, after, first),
            gripper,
        ]
    ).astype(np.float32)


def _instruction_only(spec: FeatureSpec, condition: Condition) -> np.ndarray:
    out = np.zeros(spec.condition_dim, dtype=np.float32)
    out[: spec.instruction_dim] = hashed_words(condition.instruction, spec.instruction_dim)
    return out


def _instruction_and_scene(spec: FeatureSpec, condition: Condition) -> np.ndarray:
    """The flat policy's: the instruction's words and those of the scene graph it starts
    from (`node`), where System 1 has its edge's: the entities' names only (their pixel
    numbers vary with every placement; the fixtures' places are in the state)."""
    out = np.zeros(spec.condition_dim, dtype=np.float32)
    out[: spec.instruction_dim] = hashed_words(condition.instruction, spec.instruction_dim)
    names = " ".join(sorted(node_centers(condition.node)))
    at = spec.instruction_dim
    out[at : at + spec.edge_dim] = hashed_words(names, spec.edge_dim)
    return out


CONDITIONINGS: dict[str, Callable[[FeatureSpec, Condition], np.ndarray]] = {
    "subgoal": _subgoal,
    "instruction": _instruction_only,
    "scene": _instruction_and_scene,
}


def encode_condition(spec: FeatureSpec, condition: Condition) -> np.ndarray:
    return CONDITIONINGS[spec.conditioning](spec, condition)
