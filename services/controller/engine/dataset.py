"""D_sys1 as training tensors: every control frame of the *successful* demonstrations
(section 3.4.4: System 1 imitates successes only), with its action chunk, its condition and
its done label.

A frame inside edge k is conditioned on (l, e_k, n_k, n_{k+1}) from the episode's keyframes;
its chunk is the next H recorded actions (the last action repeated past the episode's end);
it is "done" in the last `done_window` frames of its edge (the controller checks p_done once
per executed chunk prefix, so the window must cover one). The flat policies' frames carry
the instruction and, for the scene-observing one, the fixtures of the scene the episode
starts in (no subgoal), and are done in the episode's last `done_window` frames.

Episodes are split by index into training and held-out demonstrations (every
`holdout_every`-th), so the reported chunk error and done accuracy are not on training data.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from services.controller.engine.camera import (
    EdgeGeometry,
    edge_geometry,
    pixel_middle,
    scene_camera,
    scene_geometry,
)
from services.controller.engine.executor import PlanStep
from services.controller.engine.features import (
    ARM_JOINTS,
    Condition,
    FeatureSpec,
    RobotState,
    encode_condition,
    encode_state,
)
from services.controller.engine.kinematics import forward_kinematics
from shared import msgpack_numpy
from shared.conventions import OBSERVED_BEFORE_ACTION
from shared.scene_text import node_centers, read_subgoal

# Conditionings of a policy without subgoals: an episode is one segment.
EPISODE_CONDITIONINGS = frozenset({"instruction", "scene"})


@dataclass
class FrameSet:
    states: np.ndarray  # (N, state_dim), raw (normalised at training time)
    conditions: np.ndarray  # (N, condition_dim)
    reference: np.ndarray  # (N, 7): the tracked targets before each frame; chunks are relative
    chunk_index: np.ndarray  # (N, H) rows of `actions` making each frame's chunk
    actions: np.ndarray  # (M, 8) every recorded action, episodes concatenated
    done: np.ndarray  # (N,) float 0/1
    episodes: list[int]

    def __len__(self) -> int:
        return len(self.states)

    def chunks(self, rows: np.ndarray) -> np.ndarray:
        return self.actions[self.chunk_index[rows]]


def load_demonstrations(root: Path) -> list[dict[str, Any]]:
    """Every recorded episode of a task (`make data` writes `<root>/episodes/*.msgpack`),
    each tick's observation the one its action was chosen on."""
    paths = sorted((root / "episodes").glob("*.msgpack"))
    if not paths:
        raise FileNotFoundError(f"no episodes under {root / 'episodes'}: run `make data` first")
    return [observed_before_actions(msgpack_numpy.unpackb(p.read_bytes())) for p in paths]


def observed_before_actions(episode: dict[str, Any]) -> dict[str, Any]:
    """An episode whose tick t holds the observation action t was chosen on. Recordings
    from before the `observed` field held the state after each action (one tick late: a
    policy cloned from them learns to repeat the action that led to where it is); for
    those, tick t's observation is tick t-1's, and tick 0's the reset state's (the task
    reset on the episode's own seed, which is deterministic)."""
    if episode.get("observed") == OBSERVED_BEFORE_ACTION:
        return episode
    from sim.core.tasks import load_task

    task = load_task(episode["task"])
    reset = task.reset(int(episode["seed"]), task.config(episode["config"]))
    start = task.observe(reset)
    first = {
        "qpos": start["qpos"],
        "gripper_opening": start["gripper_opening"],
        "object_poses": task.object_poses(reset),
    }
    shifted = dict(episode, observed=OBSERVED_BEFORE_ACTION)
    for key, value in first.items():
        recorded = np.asarray(episode[key])
        head = np.asarray(value, dtype=recorded.dtype)[None]
        shifted[key] = np.concatenate([head, recorded[:-1]])
    return shifted


def demonstration_plan(episode: dict[str, Any]) -> list[PlanStep]:
    """A demonstration's own plan: each edge it took, with the scene it led to."""
    keyframes = episode["keyframes"]
    return [
        PlanStep(s["label"], keyframes[k + 1]["text"]) for k, s in enumerate(episode["subgoals"])
    ]


def split_episodes(
    episodes: Iterable[dict[str, Any]], holdout_every: int = 10
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    train: list[dict[str, Any]] = []
    held_out: list[dict[str, Any]] = []
    for episode in episodes:
        (held_out if episode["index"] % holdout_every == holdout_every - 1 else train).append(
            episode
        )
    return train, held_out


def tracked_targets(episode: dict[str, Any]) -> np.ndarray:
    """(T, 7) the joint targets the arm was tracking before each frame: the commanded actions
    after the simulator's limits (joint range, velocity), replayed from the reset pose. This
    is what the simulator reports as `arm_target` at run time, so chunks are learned relative
    to the same reference they are decoded against (a fast wrist turn is rate limited: the
    commanded action leads the tracked target)."""
    if "arm_target" in episode:  # recorded (noise-injected runs must use what was executed)
        return np.asarray(episode["arm_target"], dtype=np.float32)
    from sim.core.tasks import load_task

    limiter = load_task(episode["task"]).limiter
    actions = np.asarray(episode["action"], dtype=np.float64)
    out = np.empty((len(actions), ARM_JOINTS), dtype=np.float32)
    target = np.asarray(episode["qpos"][0], dtype=np.float64)
    for t, action in enumerate(actions):
        out[t] = target
        target = limiter.limit(action, target).arm_target
    return out


def frame_state(
    episode: dict[str, Any],
    t: int,
    targets: np.ndarray,
    segment_start: int,
    eef: np.ndarray | None = None,
    geometry: EdgeGeometry | None = None,
) -> RobotState:
    """The state before action t: the last command is action t-1 (at t = 0 the arm holds
    its reset pose, with the gripper open; a takeover's starts where the policy left it,
    with its last gripper command). `segment_start` may be negative: a takeover's first
    edge began before its first frame. `eef` (T, 3): the episode's end-effector positions
    (`episode_eef`)."""
    before = float(episode["action"][t - 1][7]) if t > 0 else episode.get("initial_gripper", 0.0)
    state = RobotState(
        qpos=episode["qpos"][t],
        gripper=before,
        opening=float(episode["gripper_opening"][t]),
        objects=list(episode["object_poses"][t]),
        arm_target=targets[t],
        edge_ticks=t - segment_start,
        eef=None if eef is None else eef[t],
    )
    return state if geometry is None else geometry.on(state)


def episode_eef(episode: dict[str, Any]) -> np.ndarray:
    """(T, 3) the end-effector position at every frame, from the recorded joints."""
    return forward_kinematics(episode["task"]).eef(np.asarray(episode["qpos"]))


def _segments(episode: dict[str, Any], spec: FeatureSpec) -> list[tuple[int, int, Condition]]:
    """(start, end, condition) of each conditioning segment of an episode. The start is the
    tick the segment began at, relative to the first frame: negative for a takeover's first
    edge (and for the flat policy's one segment, the episode, in a takeover)."""
    length = len(episode["action"])
    instruction = episode["instruction"]
    if spec.conditioning in EPISODE_CONDITIONINGS:  # the flat policies: one segment
        # the scene graph the episode (or, in a takeover, the policy's part) starts from
        start_scene = episode["keyframes"][0]["text"] if spec.scene_points else ""
        condition = Condition(instruction, node=start_scene)
        return [(-int(episode.get("first_tick", 0)), length, condition)]
    keyframes = episode["keyframes"]
    out = []
    for k, subgoal in enumerate(episode["subgoals"]):
        condition = Condition(
            instruction, subgoal["label"], keyframes[k]["text"], keyframes[k + 1]["text"]
        )
        out.append((subgoal["start"], min(subgoal["end"], length), condition))
    return out


# A verb needs this many demonstrated edges before its goal points get a shift.
MIN_GOAL_SHIFT_EDGES = 5


def _goal_pixels(
    episodes: Iterable[dict[str, Any]],
) -> list[tuple[str, tuple[float, float], np.ndarray]]:
    """(verb, the goal's continuous pixel in the next node, where the edge's object was at
    the edge's end) for every edge of the successful `episodes` whose object was matched
    and whose next node places it."""
    found = []
    for episode in episodes:
        if episode["outcome"]["status"] != "success":
            continue
        keyframes, poses = episode["keyframes"], episode["object_poses"]
        last = len(poses) - 1
        for k, subgoal in enumerate(episode["subgoals"]):
            first = max(subgoal["start"], 0)
            began = episode.get("first_edge_poses") if subgoal["start"] < 0 else None
            objects = list(poses[first] if began is None else began)
            edge = subgoal["label"]
            after = keyframes[k + 1]["text"]
            geometry = edge_geometry(episode["task"], edge, keyframes[k]["text"], after, objects)
            if geometry.goal_point is None or geometry.argument_object is None:
                continue
            subject = read_subgoal(edge).args[0]
            ended = np.asarray(poses[min(subgoal["end"], last)][geometry.argument_object][:3])
            found.append(
                (read_subgoal(edge).verb, pixel_middle(node_centers(after)[subject]), ended)
            )
    return found


def _by_verb(
    episodes: Iterable[dict[str, Any]], min_edges: int
) -> tuple[str, dict[str, list[tuple[tuple[float, float], np.ndarray]]]]:
    """The task of `episodes` and their goal pixels by verb, verbs with `min_edges` or more."""
    episodes = list(episodes)
    grouped: dict[str, list[tuple[tuple[float, float], np.ndarray]]] = {}
    for verb, pixel, ended in _goal_pixels(episodes):
        grouped.setdefault(verb, []).append((pixel, ended))
    task = str(episodes[0]["task"]) if episodes else ""
    return task, {v: found for v, found in sorted(grouped.items()) if len(found) >= min_edges}


def _residuals(
    task: str, found: list[tuple[tuple[float, float], np.ndarray]], z: float
) -> np.ndarray:
    camera = scene_camera(task)
    return np.array([ended - camera.backproject(pixel, z) for pixel, ended in found])


def fit_goal_shifts(
    episodes: Iterable[dict[str, Any]],
    min_edges: int = MIN_GOAL_SHIFT_EDGES,
    planes: tuple[tuple[str, float], ...] = (),
) -> tuple[tuple[str, float, float, float], ...]:
    """FeatureSpec.goal_shifts from successful demonstrations: per edge verb, the mean of
    (where the edge's object was at the edge's end) - (its goal point back-projected onto
    the verb's plane in `planes`, else the table's), over the edges whose object was matched
    and whose next node places it. Fit on the training episodes only; the held-out ones
    then measure it."""
    task, grouped = _by_verb(episodes, min_edges)
    shifts = []
    for verb, found in grouped.items():
        mean = _residuals(task, found, dict(planes).get(verb, 0.0)).mean(axis=0)
        x, y, z = (round(float(v), 4) for v in mean)
        shifts.append((verb, x, y, z))
    return tuple(shifts)


def best_goal_plane(
    task: str,
    found: list[tuple[tuple[float, float], np.ndarray]],
    heights: Iterable[float],
) -> tuple[float, float]:
    """(height, mean error in m): of `heights`, the plane whose back-projections of the
    pixels in `found`, each paired with the point it should give, plus their mean residual,
    come nearest to those points in the table's plane."""
    best: tuple[float, float] | None = None
    for z in heights:
        residuals = _residuals(task, found, z)
        error = float(np.linalg.norm((residuals - residuals.mean(axis=0))[:, :2], axis=1).mean())
        if best is None or error < best[1]:
            best = (float(z), error)
    if best is None:
        raise ValueError("no heights to try")
    return best


# Heights (m) tried for a verb's goal plane: the table up to an object held aloft.
GOAL_PLANE_HEIGHTS = tuple(round(0.005 * i, 3) for i in range(61))


def fit_goal_planes(
    episodes: Iterable[dict[str, Any]],
    min_edges: int = MIN_GOAL_SHIFT_EDGES,
    heights: Iterable[float] = GOAL_PLANE_HEIGHTS,
) -> tuple[tuple[str, float], ...]:
    """FeatureSpec.goal_planes from successful demonstrations: per edge verb, the height
    whose back-projected goal points, plus their mean residual on that plane (the verb's
    goal shift), come nearest (mean distance in the table's plane) to where the edges'
    objects ended up. Fit on the training episodes only."""
    task, grouped = _by_verb(episodes, min_edges)
    planes = [(verb, best_goal_plane(task, found, heights)[0]) for verb, found in grouped.items()]
    return tuple(planes)


def build_frames(
    episodes: Iterable[dict[str, Any]], spec: FeatureSpec, horizon: int, done_window: int = 8
) -> FrameSet:
    states, conditions, reference, chunk_rows, done, actions = [], [], [], [], [], []
    used: list[int] = []
    offset = 0
    for episode in episodes:
        if episode["outcome"]["status"] != "success":
            continue
        length = len(episode["action"])
        used.append(int(episode["index"]))
        actions.append(np.asarray(episode["action"], dtype=np.float32))
        targets = tracked_targets(episode)
        eef = episode_eef(episode) if spec.eef_relative else None
        for start, end, condition in _segments(episode, spec):
            encoded = encode_condition(spec, condition)
            geometry = None
            first = max(start, 0)
            if spec.eef_relative and condition.edge:  # matched where the edge starts, as live
                # a takeover's first edge began before its frames: its poses then are kept
                began = episode.get("first_edge_poses") if start < 0 else None
                poses = list(episode["object_poses"][first] if began is None else began)
                geometry = edge_geometry(
                    episode["task"],
                    condition.edge,
                    condition.node,
                    condition.next_node,
                    poses,
                    spec.goal_shift(read_subgoal(condition.edge).verb),
                    spec.goal_plane(read_subgoal(condition.edge).verb),
                )
            elif spec.scene_points:  # as the executor does where the flat policy starts
                poses = list(episode["object_poses"][first])
                geometry = scene_geometry(episode["task"], condition.node, poses, spec.scene_points)
            for t in range(first, end):
                state = frame_state(episode, t, targets, start, eef, geometry)
                states.append(encode_state(spec, state))
                conditions.append(encoded)
                reference.append(targets[t])
                chunk_rows.append(offset + np.minimum(np.arange(t, t + horizon), length - 1))
                done.append(1.0 if t >= end - done_window else 0.0)
        offset += length
    if not states:
        raise ValueError("no successful demonstrations to train on")
    return FrameSet(
        states=np.stack(states).astype(np.float32),
        conditions=np.stack(conditions).astype(np.float32),
        reference=np.stack(reference).astype(np.float32),
        chunk_index=np.stack(chunk_rows),
        actions=np.concatenate(actions),
        done=np.asarray(done, dtype=np.float32),
        episodes=used,
    )


def to_tensors(frames: FrameSet, rows: np.ndarray, normalizer: Any) -> dict[str, torch.Tensor]:
    chunks = normalizer.encode_actions(frames.chunks(rows), frames.reference[rows])
    return {
        "state": torch.from_numpy(normalizer.encode_state(frames.states[rows])),
        "condition": torch.from_numpy(frames.conditions[rows]),
        "chunk": torch.from_numpy(chunks),
        "done": torch.from_numpy(frames.done[rows]),
    }
