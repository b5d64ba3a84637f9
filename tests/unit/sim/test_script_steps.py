"""Demonstration scripts as subgoal steps: a run can start at any edge, from wherever the
robot is (a takeover of a policy's rollout), on the real physics."""

import numpy as np
import pytest

from sim.core.scripted.drawer_packing import packing_script
from sim.core.scripted.scripts import script_for
from sim.core.scripted.skills import CARRY_Z, pick_up
from sim.core.scripted.steps import run_steps
from sim.core.scripted.teleop import Teleoperator
from sim.core.tasks import load_task


@pytest.mark.parametrize(
    ("strategy", "labels"),
    [
        ("pick", ["pick(box)", "place(box, table)", "grasp(spam can)", "put(spam can, drawer)"]),
        ("push", ["push(box)", "grasp(spam can)", "put(spam can, drawer)"]),
        ("leave", ["grasp(spam can)", "put(spam can, drawer)"]),
    ],
)
def test_packing_scripts_name_the_demonstrated_edges(strategy: str, labels: list[str]) -> None:
    task = load_task("drawer_packing")
    state = task.reset(seed=1, config=task.config("centre-box-spam"))
    script = packing_script(task, state, strategy)  # type: ignore[arg-type]
    assert script.labels == [*labels, "close(drawer)"]
    assert script.yaw == pytest.approx(np.pi / 2)


def test_a_second_operator_finishes_a_plan_from_where_the_first_left_it() -> None:
    task = load_task("plug_insertion")
    state = task.reset(seed=3, config=task.config("strip2-centre"))
    path = tuple(state.config.params["chargers"])
    script = script_for(task, state, path)
    first = Teleoperator(task, state, np.random.default_rng(0))
    for step in script.steps[:2]:  # the first charger: grasped and inserted
        first.begin(step.label)
        assert step.act(first)
    second = Teleoperator(task, first.state, np.random.default_rng(1))
    run_steps(second, script, first=2)  # False: the episode ended (in success) on the way
    assert second.state.outcome.status == "success", second.state.outcome
    assert [s.label for s in second.subgoals] == script.labels[2:]


def test_taking_over_a_grasp_that_already_holds_only_lifts() -> None:
    task = load_task("plug_insertion")
    state = task.reset(seed=3, config=task.config("strip2-centre"))
    first = Teleoperator(task, state, np.random.default_rng(0))
    p = first.pose("charger_small")
    assert first.grip(False, ticks=4)
    assert first.move([p[0], p[1], p[2] + 0.14], ticks=30)
    assert first.move([p[0], p[1], p[2] + 0.04], ticks=20)
    assert first.grip(True)  # held, not lifted: where a policy's grasp might be handed over
    assert task.grasped(first.state, "charger_small")
    second = Teleoperator(task, first.state, np.random.default_rng(1))
    assert pick_up(second, "charger_small", 0.04)
    assert not second.events  # never opened: opening there would drop it
    assert task.grasped(second.state, "charger_small")
    assert second.eef()[2] == pytest.approx(CARRY_Z, abs=0.01)


def test_taking_over_a_placement_under_way_lowers_it_without_lifting_it_first() -> None:
    from sim.core.scripted.drawer_packing import DRAWER_FLOOR_Z, _target_spot
    from sim.core.scripted.skills import place_at
    from sim.core.tasks.drawer_packing.task import TARGETS

    task = load_task("drawer_packing")
    state = task.reset(seed=1, config=task.config("centre-box-spam"))
    first = Teleoperator(task, state, np.random.default_rng(0), yaw=np.pi / 2)
    spot = _target_spot(first, task, "leave")  # type: ignore[arg-type]
    origin_z = DRAWER_FLOOR_Z + TARGETS["spam"].height / 2
    assert pick_up(first, "target", 0.0)
    offset = first.eef() - first.pose("target")
    assert first.move([spot[0] + offset[0], spot[1] + offset[1], CARRY_Z], ticks=35)
    assert first.move([spot[0] + offset[0], spot[1] + offset[1], origin_z + offset[2] + 0.05])
    start = first.eef()[2]
    heights: list[float] = []
    second = Teleoperator(
        task,
        first.state,
        np.random.default_rng(1),
        on_tick=lambda before, action, after: heights.append(float(second.eef()[2])),
        yaw=np.pi / 2,
    )
    place_at(second, "target", spot, origin_z)
    lowest = int(np.argmin(heights))
    assert max(heights[: lowest + 1]) <= start + 0.005  # straight down, no lift first
    assert not task.grasped(second.state, "target")  # released in the drawer
