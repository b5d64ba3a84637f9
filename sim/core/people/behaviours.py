"""The situations MASK is played (section 4.4): one person approaching and waving, standing
and staring, raising one or both hands, walking past, leaving; groups of 2-4 taking turns.
A behaviour maps time to the poses of its people; `pose_stream` samples it at a frame rate
with Gaussian keypoint noise and dropped frames (a person missing from a frame), seeded.
Registered by name; an unknown name fails with the known ones."""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from sim.core.people.skeleton import Pose, facing_robot, keypoints

Scene = Callable[[float], dict[int, Pose]]


def approach_and_wave(rng: random.Random) -> Scene:
    start, speed = rng.uniform(3.5, 4.5), rng.uniform(0.5, 0.8)
    side = rng.uniform(-0.5, 0.5)

    def scene(t: float) -> dict[int, Pose]:
        x = max(1.0, start - speed * t)
        swing = 0.15 * math.sin(2 * math.pi * 2.0 * t) if t > 1.0 else 0.0
        return {1: Pose(x, side, facing_robot(x, side), right_hand_up=t > 1.0, right_swing=swing)}

    return scene


def stand_and_stare(rng: random.Random) -> Scene:
    x, y = rng.uniform(1.0, 1.4), rng.uniform(-0.4, 0.4)
    return lambda t: {1: Pose(x, y, facing_robot(x, y))}


def raise_one_hand(rng: random.Random) -> Scene:
    x, y = rng.uniform(1.5, 2.5), rng.uniform(-0.5, 0.5)
    return lambda t: {1: Pose(x, y, facing_robot(x, y), left_hand_up=t > 1.0)}


def raise_both_hands(rng: random.Random) -> Scene:
    x, y = rng.uniform(1.5, 2.5), rng.uniform(-0.5, 0.5)
    up = 1.0
    return lambda t: {1: Pose(x, y, facing_robot(x, y), left_hand_up=t > up, right_hand_up=t > up)}


def walk_past(rng: random.Random) -> Scene:
    x, speed = rng.uniform(1.5, 2.5), rng.uniform(0.8, 1.2)
    direction = rng.choice((-1, 1))

    def scene(t: float) -> dict[int, Pose]:
        y = direction * (-3.0 + speed * t)
        return {1: Pose(x, y, math.pi / 2 * direction)}  # looking where they walk

    return scene


def leave(rng: random.Random) -> Scene:
    start, speed = rng.uniform(1.0, 1.5), rng.uniform(0.5, 0.8)
    y = rng.uniform(-0.4, 0.4)
    return lambda t: {1: Pose(start + speed * t, y, math.atan2(y, start + speed * t))}


def group(size: int) -> Callable[[random.Random], Scene]:
    """`size` people in an arc; each in turn raises a hand and waves for a while."""

    def make(rng: random.Random) -> Scene:
        spots = [
            (rng.uniform(1.8, 2.6) * math.cos(a), rng.uniform(1.8, 2.6) * math.sin(a))
            for a in np.linspace(-0.6, 0.6, size)
        ]
        turn_s = rng.uniform(3.0, 5.0)

        def scene(t: float) -> dict[int, Pose]:
            active = int(t // turn_s) % size
            poses = {}
            for i, (x, y) in enumerate(spots):
                waving = i == active
                swing = 0.15 * math.sin(2 * math.pi * 2.0 * t) if waving else 0.0
                poses[i + 1] = Pose(
                    x, y, facing_robot(x, y), right_hand_up=waving, right_swing=swing
                )
            return poses

        return scene

    return make


BEHAVIOURS: dict[str, Callable[[random.Random], Scene]] = {
    "approach_and_wave": approach_and_wave,
    "stand_and_stare": stand_and_stare,
    "raise_one_hand": raise_one_hand,
    "raise_both_hands": raise_both_hands,
    "walk_past": walk_past,
    "leave": leave,
    "group_of_2": group(2),
    "group_of_3": group(3),
    "group_of_4": group(4),
}


@dataclass(frozen=True)
class StreamOptions:
    fps: float = 30.0
    duration_s: float = 8.0
    noise_m: float = 0.005  # keypoint noise, standard deviation
    drop: float = 0.02  # chance that a person is missing from a frame


def pose_stream(
    name: str, seed: int, options: StreamOptions | None = None
) -> Iterator[tuple[float, dict[int, np.ndarray]]]:
    """(t, person id -> COCO-17 keypoints) frames of behaviour `name`, seeded."""
    if name not in BEHAVIOURS:
        raise KeyError(f"unknown behaviour {name!r}; known: {', '.join(BEHAVIOURS)}")
    options = options or StreamOptions()
    rng = random.Random(seed)
    noise = np.random.default_rng(seed)
    scene = BEHAVIOURS[name](rng)
    for k in range(int(options.duration_s * options.fps)):
        t = k / options.fps
        frame = {
            person: keypoints(pose) + noise.normal(0.0, options.noise_m, (17, 3))
            for person, pose in scene(t).items()
            if rng.random() >= options.drop
        }
        yield t, frame
