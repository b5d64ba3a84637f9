"""Takeovers of System 1's rollouts: the committed plug-insertion policy rolls out a real
scripted demonstration's plan on the real physics, the scripted operator takes over, and
what it did is a demonstration the dataset reads as the policy saw it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pipelines.takeovers.takeover import (
    CappedLink,
    TakeoverReached,
    record_takeover,
    rollout,
)
from services.controller.engine.checkpoint import LoadedPolicy, load_checkpoint
from services.controller.engine.dataset import build_frames, frame_state, tracked_targets
from services.controller.engine.executor import ExecutionOptions
from services.controller.engine.features import FeatureSpec
from sim.core.scripted.teleop import OperatorStyle
from sim.core.tasks import load_task
from tests.support.controller_checkpoints import recorded_demonstrations

COMMITTED = Path(__file__).resolve().parents[3] / "models/vine/controller/plug_insertion-subgoal"


@pytest.fixture(scope="module")
def policy() -> LoadedPolicy:
    return load_checkpoint(COMMITTED)


@pytest.fixture(scope="module")
def demonstration() -> dict[str, Any]:
    return recorded_demonstrations(1)[0]


@pytest.fixture(scope="module")
def takeover(policy: LoadedPolicy, demonstration: dict[str, Any]) -> dict[str, Any]:
    for seed in range(6):
        record = record_takeover(
            policy,
            demonstration,
            index=seed,
            rng=np.random.default_rng(seed),
            options=ExecutionOptions(seed=seed),
            style=OperatorStyle(),
        )
        if record is not None:
            return record
    raise AssertionError("six draws and nothing to take over")


async def _act(link: CappedLink, n: int) -> None:
    row = np.append(link.state.arm_target, 0.0)
    await link.act(np.repeat(row[None], n, axis=0))


def test_a_capped_link_stops_at_its_tick_and_leaves_the_state_alone() -> None:
    import asyncio

    task = load_task("plug_insertion")
    link = CappedLink(task, task.reset(0, task.config("strip2-centre")), cap=5)
    with pytest.raises(TakeoverReached):
        asyncio.run(_act(link, 8))
    assert link.state.tick == 5
    asyncio.run(link.hold())
    assert link.state.tick == 5


def test_a_takeover_starts_where_the_policy_left_the_robot(
    policy: LoadedPolicy, demonstration: dict[str, Any], takeover: dict[str, Any]
) -> None:
    cap = takeover["first_tick"]
    again = rollout(policy, demonstration, ExecutionOptions(seed=takeover["index"]), cap)
    assert again.link.state.tick == cap
    observed = again.link.task.observe(again.link.state)
    np.testing.assert_allclose(takeover["qpos"][0], observed["qpos"], atol=1e-6)
    n = len(takeover["action"])
    for key in ("qpos", "arm_target", "gripper_opening", "object_poses"):
        assert len(takeover[key]) == n
    assert takeover["initial_gripper"] == pytest.approx(float(again.link.state.gripper))


def test_a_takeover_continues_the_policy_edge_and_then_the_plan(
    demonstration: dict[str, Any], takeover: dict[str, Any]
) -> None:
    labels = [s["label"] for s in demonstration["subgoals"]]
    k = takeover["takeover"]["edge_index"]
    subgoals = takeover["subgoals"]
    assert [s["label"] for s in subgoals] == labels[k : k + len(subgoals)]
    # the edge began before the first frame, by as long as the policy had been on it
    assert subgoals[0]["start"] == -takeover["takeover"]["policy_edge_ticks"] <= 0
    assert [s["end"] for s in subgoals[:-1]] == [s["start"] for s in subgoals[1:]]
    assert len(takeover["keyframes"]) == len(subgoals) + 1
    assert takeover["keyframes"][0]["edge"] == labels[k]


def test_the_dataset_reads_a_takeover_as_the_policy_saw_it(takeover: dict[str, Any]) -> None:
    if takeover["outcome"]["status"] != "success":
        pytest.skip("this draw's takeover failed: training would leave it out")
    system1, flat = FeatureSpec(), FeatureSpec(conditioning="instruction")
    frames = build_frames([takeover], system1, horizon=16)
    assert len(frames) == len(takeover["action"])
    progress = frames.states[0, system1.progress_index] * 100
    assert progress == pytest.approx(min(takeover["takeover"]["policy_edge_ticks"], 400))
    flat_frames = build_frames([takeover], flat, horizon=16)
    progress = flat_frames.states[0, flat.progress_index] * 100
    assert progress == pytest.approx(min(takeover["first_tick"], 400))
    first = frame_state(takeover, 0, tracked_targets(takeover), -takeover["first_tick"])
    assert first.gripper == takeover["initial_gripper"]


def test_collected_takeovers_resume_and_start_afresh_for_another_policy(
    tmp_path: Path, demonstration: dict[str, Any]
) -> None:
    import json
    import shutil

    from pipelines.takeovers.collection import collect
    from shared import msgpack_numpy

    episodes = tmp_path / "data" / "plug_insertion" / "episodes"
    episodes.mkdir(parents=True)
    (episodes / "00000.msgpack").write_bytes(msgpack_numpy.packb(demonstration))
    data = tmp_path / "data"
    summary = collect("plug_insertion", COMMITTED, 2, data)
    staging = data / "plug_insertion" / "takeover" / "episodes"
    made = sorted(p.name for p in staging.iterdir())
    assert len(made) == 2 and all(n.endswith((".msgpack", ".none")) for n in made)
    assert summary["sources"] == 1
    assert summary["recorded"] == sum(n.endswith(".msgpack") for n in made)
    assert collect("plug_insertion", COMMITTED, 2, data)["this_run"] == {}  # nothing left to do
    other = tmp_path / "other"
    shutil.copytree(COMMITTED, other)
    manifest = json.loads((other / "manifest.json").read_text())
    (other / "manifest.json").write_text(json.dumps({**manifest, "note": "another policy"}))
    again = collect("plug_insertion", other, 1, data)
    assert sum(again["this_run"].values()) == 1  # the other policy's rollouts start afresh
    assert json.loads((staging.parent / "manifest.json").read_text())["checkpoint"] == str(other)
