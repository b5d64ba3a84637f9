"""Plug insertion's outcome depends on the insertion order through the geometry alone:
with the rectangular charger's flap towards the next socket, putting it in early blocks the
next socket; with the flap turned away, every order works."""

import numpy as np
import pytest

from sim.core.scripted.plug_insertion import run_insertion
from sim.core.tasks import load_task


@pytest.mark.parametrize(
    ("config", "order", "status"),
    [
        ("strip3-flap-next-centre", ("small", "round", "rectangular"), "success"),
        ("strip3-flap-next-centre", ("rectangular", "small", "round"), "failure"),
        ("strip3-flap-next-centre", ("small", "rectangular", "round"), "failure"),
        ("strip3-flap-away-centre", ("rectangular", "small", "round"), "success"),
        ("strip2-left", ("small", "rectangular"), "success"),
        ("strip2-left", ("rectangular", "small"), "failure"),
    ],
)
def test_outcome_follows_the_order(config: str, order: tuple[str, ...], status: str) -> None:
    task = load_task("plug_insertion")
    state = task.reset(seed=0, config=task.config(config))
    op = run_insertion(task, state, order, np.random.default_rng(0))  # type: ignore[arg-type]
    assert op.state.outcome.status == status, op.state.outcome
    if status == "failure":
        assert "outside a socket" in op.state.outcome.reason
    assert [e.closed for e in op.events][:4] == [False, True, False, False]
