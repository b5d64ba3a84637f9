"""Drawer packing: PICK, PUSH and LEAVE are all physically possible, and a can left standing
on the distractor is not packed (it stands above the drawer, under the cabinet's top panel)."""

import numpy as np
import pytest

from sim.core.scripted import drawer_packing as scripts
from sim.core.scripted.skills import pick_up, place_at
from sim.core.scripted.teleop import Teleoperator
from sim.core.tasks import load_task
from sim.core.tasks.drawer_packing.task import DISTRACTORS, TARGETS


@pytest.mark.parametrize("strategy", scripts.STRATEGIES)
def test_every_strategy_can_succeed(strategy: str) -> None:
    task = load_task("drawer_packing")
    state = task.reset(seed=1, config=task.config("centre-box-spam"))
    op = scripts.run_packing(task, state, strategy, np.random.default_rng(1))  # type: ignore[arg-type]
    assert op.state.outcome.status == "success", op.state.outcome
    assert task.drawer_opening(op.state) < 0.012  # type: ignore[attr-defined]


def test_a_can_stacked_on_the_distractor_jams_the_drawer() -> None:
    task = load_task("drawer_packing")
    state = task.reset(seed=1, config=task.config("centre-box-spam"))
    op = Teleoperator(task, state, np.random.default_rng(1), yaw=np.pi / 2)
    d = op.pose("distractor")
    top = d[2] + DISTRACTORS["box"].height / 2
    assert pick_up(op, "target", 0.0)
    # Standing on the distractor the can rises above the drawer: it is not inside it, and
    # pushing the drawer shut would ram it into the cabinet's top panel.
    if place_at(op, "target", d[:2], top + TARGETS["spam"].height / 2):
        scripts._close_drawer(op, task)  # type: ignore[arg-type]
        op.wait(40)
    assert op.state.outcome.status == "failure"
    assert "jammed" in op.state.outcome.reason or "outside" in op.state.outcome.reason
