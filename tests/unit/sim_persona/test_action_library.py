"""The action library: 91 trajectories inside the limits and free of self-contact, the
yaw variants, and in-betweening under the velocity limits."""

import math

import numpy as np
import pytest

from shared.conventions import CONTROL_HZ
from shared.models.persona import MOTIONS
from sim.core.persona.action_library import YAWS, UnknownMotion, library, yaw_index_for
from sim.core.persona.library_check import check_library
from sim.core.persona.robot import WAIST_YAW
from sim.core.persona.trajectory import in_between, sample_keyframes


def test_yaws_are_the_seeds_seven() -> None:
    assert YAWS == pytest.approx([-math.pi / 3 + math.pi * i / 9 for i in range(7)])


def test_the_91_trajectories_are_inside_the_limits_and_collision_free() -> None:
    lib = library()
    assert len(list(lib.trajectories())) == 91
    problems = check_library(lib)
    assert problems == [], "\n".join(map(str, problems[:20]))


@pytest.mark.parametrize("motion", MOTIONS)
def test_each_motion_lasts_two_to_four_seconds_and_moves(motion: str) -> None:
    base = library().trajectory(motion, 3)
    duration = (len(base) - 1) / CONTROL_HZ
    assert 2.0 <= duration <= 4.0
    assert np.ptp(base, axis=0).max() > 0.05  # something moves, even standing still
    assert np.allclose(base[0], base[-1])  # from rest to rest: motions chain


def test_a_yaw_variant_turns_only_the_waist_yaw() -> None:
    lib = library()
    middle, turned = lib.trajectory("cry", 3), lib.trajectory("cry", 0)
    difference = turned - middle
    assert np.allclose(difference[:, WAIST_YAW], YAWS[0])
    assert np.allclose(np.delete(difference, WAIST_YAW, axis=1), 0.0)


@pytest.mark.parametrize(
    ("heading", "index"),
    [(0.0, 3), (0.3, 4), (-0.3, 2), (math.pi / 3, 6), (2.5, 6), (-2.5, 0), (-0.18, 2)],
)
def test_yaw_index_for_takes_the_nearest_variant(heading: float, index: int) -> None:
    assert yaw_index_for(heading) == index


def test_in_betweening_from_anywhere_respects_the_limits_and_lands_on_the_motion() -> None:
    lib = library()
    robot = lib.robot
    rng = np.random.default_rng(0)
    for motion in ("wave hand big", "cross arms", "look around"):
        for yaw in (0, 6):
            start = rng.uniform(robot.joint_lower, robot.joint_upper)
            plan = lib.plan(start, motion, yaw)
            target = lib.trajectory(motion, yaw)
            assert np.allclose(plan[-len(target) :], target)
            path = np.vstack([start, plan])
            steps = np.abs(np.diff(path, axis=0))
            assert np.all(steps <= robot.velocity_limit / CONTROL_HZ + 1e-9)
            assert np.all(plan >= robot.joint_lower - 1e-9)
            assert np.all(plan <= robot.joint_upper + 1e-9)


def test_the_in_between_is_as_short_as_the_slowest_joint_allows() -> None:
    limit = np.array([1.0, 2.0])
    q0, q1 = np.zeros(2), np.array([1.0, 1.0])  # the first joint is the slow one
    bridge = in_between(q0, q1, limit)
    # 15/8 rad over T at 95 % of 1 rad/s: T = 1.97 s, 40 ticks, 39 before the target.
    assert len(bridge) == 39
    assert in_between(q1, q1, limit).shape == (0, 2)
    speed = np.abs(np.diff(np.vstack([q0, bridge, q1]), axis=0)).max(axis=0) * CONTROL_HZ
    assert np.all(speed <= limit) and speed[0] > 0.9  # close to the limit: not wasteful


def test_a_plan_from_the_motions_start_goes_straight_in() -> None:
    lib = library()
    start = lib.trajectory("small bow", 2)[0]
    assert np.array_equal(lib.plan(start, "small bow", 2), lib.trajectory("small bow", 2))


def test_actions_carry_the_face_and_unknown_motions_list_the_known() -> None:
    lib = library()
    actions = lib.actions(lib.robot.home, "yawn", 3, face=10)
    assert actions.shape[1] == 21 and np.all(actions[:, -1] == 10)
    with pytest.raises(UnknownMotion, match="known: wave hand big"):
        lib.trajectory("moonwalk", 3)
    with pytest.raises(IndexError):
        lib.trajectory("yawn", 7)


def test_keyframes_are_joined_without_overshoot() -> None:
    keyframes = [(0.0, np.array([0.0])), (1.0, np.array([1.0])), (2.0, np.array([1.0]))]
    samples = sample_keyframes(keyframes)
    assert len(samples) == 41 and samples.max() <= 1.0 + 1e-12 and samples.min() >= 0.0
    assert samples[1, 0] - samples[0, 0] < 0.01  # starts at rest
