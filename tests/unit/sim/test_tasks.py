"""Every registered task: configs, reset, step, limits, no NaNs (MuJoCo Playground's
one-test-for-all-environments)."""

import numpy as np
import pytest

from sim.core.physics.control import ActionError
from sim.core.tasks import TASKS, ManipulationTask, load_task

# Manipulation tasks have unseen splits and seeded placements; a stage has neither.
MANIPULATION = sorted(n for n in TASKS if isinstance(load_task(n), ManipulationTask))


@pytest.mark.parametrize("name", sorted(TASKS))
def test_every_config_resets_and_steps_without_nans(name: str) -> None:
    task = load_task(name)
    splits = {c.split for c in task.configs().values()}
    assert "seen" in splits
    if isinstance(task, ManipulationTask):
        assert len(splits) >= 2  # seen and at least one unseen split
    for config in task.configs().values():
        state = task.reset(seed=1, config=config)
        assert state.outcome.status == "running", (config.name, state.outcome)
        hold = np.append(state.arm_target, 0.0)
        for _ in range(5):
            state = task.step(state, hold)
        obs = task.observe(state)
        assert np.isfinite(obs["qpos"]).all() and np.isfinite(obs["qvel"]).all()
        assert all(np.isfinite(p).all() for p in obs["objects"].values())
        assert state.tick == 5


@pytest.mark.parametrize("name", MANIPULATION)
def test_seeds_change_placements_and_repeat_exactly(name: str) -> None:
    task = load_task(name)
    config = task.default_config()
    a = task.observe(task.reset(seed=1, config=config))["objects"]
    b = task.observe(task.reset(seed=1, config=config))["objects"]
    c = task.observe(task.reset(seed=2, config=config))["objects"]
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert any(not np.allclose(a[k], c[k]) for k in a)


def test_actions_are_validated_clamped_and_rate_limited() -> None:
    task = load_task("tabletop")
    state = task.reset(seed=0)
    with pytest.raises(ActionError, match="shape"):
        task.step(state, np.zeros(5))
    with pytest.raises(ActionError, match="NaN"):
        task.step(state, np.full(8, np.nan))
    far = np.append(task.robot.joint_upper + 1.0, 2.0)
    moved = task.step(state, far)
    assert moved.clamped and moved.rate_limited
    step = np.abs(moved.arm_target - state.arm_target)
    assert np.all(step <= task.robot.velocity_limit / 20 + 1e-9)
    assert np.all(moved.arm_target <= task.robot.joint_upper)


def test_unknown_names_list_the_known_ones() -> None:
    with pytest.raises(KeyError, match=r"known tasks: .*tabletop"):
        load_task("nope")
    with pytest.raises(KeyError, match="known: red-in-yellow"):
        load_task("tabletop").config("nope")
