"""The demonstration pipeline end to end on a few episodes: plans cover every path, episodes
are segmented into subgoal edges with a scene graph at each keyframe, D_sys2 holds the first
exit of each episode, and the LeRobotDataset v3.0 export reads back identically."""

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from pipelines.vine_data.datasets import read_sys2
from pipelines.vine_data.generate import generate, load_episodes
from pipelines.vine_data.lerobot_format import import_lerobot
from pipelines.vine_data.plans import EVALUATION_SEED_BASE, plan_demos


def test_plans_balance_every_path_of_every_seen_config() -> None:
    plans = plan_demos("plug_insertion", 450)
    cells = {(p.config, p.path) for p in plans}
    assert len(cells) == 6 * 6 + 3 * 2  # six 3-socket configs x 6 orders, three 2-socket x 2
    counts = [sum(1 for p in plans if (p.config, p.path) == c) for c in cells]
    assert max(counts) - min(counts) <= 1
    assert {p.operator for p in plans} == {0, 1, 2, 3}
    assert max(p.seed for p in plans) < EVALUATION_SEED_BASE
    drawer = plan_demos("drawer_packing", 240)
    assert {p.path for p in drawer} == {("pick",), ("push",), ("leave",)}
    assert len({p.config for p in drawer}) == 16


@pytest.fixture(scope="module")
def generated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("demos")
    generate("drawer_packing", 3, out, workers=1, boxes="projection")
    return out / "drawer_packing"


def test_episodes_are_segmented_with_a_graph_at_each_keyframe(generated: Path) -> None:
    episodes = load_episodes(generated / "episodes")
    assert [e["path"] for e in episodes] == [["pick"], ["push"], ["leave"]]
    for e in episodes:
        labels = [s["label"] for s in e["subgoals"]]
        assert labels[-1] == "close(drawer)" or e["outcome"]["status"] == "failure"
        assert len(e["keyframes"]) == len(e["subgoals"]) + 1
        assert all(k["text"].startswith("gripper") for k in e["keyframes"])
        assert e["action"].shape == (e["outcome"]["tick"], 8)
        starts = [s["start"] for s in e["subgoals"]]
        assert starts == sorted(starts)
    assert [s["label"] for s in episodes[0]["subgoals"]][:2] == ["pick(box)", "place(box, table)"]


def test_sys2_holds_transitions_and_first_exits(generated: Path) -> None:
    rows = read_sys2(generated / "sys2.jsonl")
    assert {r["episode"] for r in rows} == {0, 1, 2}
    for episode in {r["episode"] for r in rows}:
        steps = [r for r in rows if r["episode"] == episode]
        assert [r["terminal"] for r in steps] == [False] * (len(steps) - 1) + [True]
        assert steps[-1]["outcome"] in ("success", "failure")
        assert all(r["outcome"] == "running" for r in steps[:-1])
        assert steps[1]["history"] == [steps[0]["edge"]]


def test_lerobot_export_round_trips(generated: Path) -> None:
    root = generated / "lerobot"
    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 20
    assert info["features"]["action"]["shape"] == [8]
    # The policy endpoint's observation/state: 7 joints, gripper command, finger gap.
    assert info["features"]["observation.state"]["shape"] == [9]
    tasks = pq.read_table(root / "meta" / "tasks.parquet")
    assert tasks.num_rows == 1 and tasks.column("task_index").to_pylist() == [0]
    # The task text is the index a pandas reader (LeRobot's) takes: dataset[i]["task"] is it.
    pandas_meta = json.loads(tasks.schema.metadata[b"pandas"])
    assert pandas_meta["index_columns"] == ["task"]
    frames = pq.read_table(root / "data" / "chunk-000" / "file-000.parquet")
    assert frames.num_rows == info["total_frames"]
    assert set(frames.column_names) >= {"subgoal.index", "subgoal.done", "episode.success"}
    original = load_episodes(generated / "episodes")
    back = import_lerobot(root)
    for a, b in zip(original, back, strict=True):
        np.testing.assert_array_equal(a["action"], b["action"])
        np.testing.assert_array_equal(a["qpos"], b["qpos"])
        np.testing.assert_array_equal(a["gripper_opening"], b["gripper_opening"])
        assert a["subgoals"] == b["subgoals"] and a["outcome"]["status"] == b["outcome"]["status"]
    done = np.asarray(frames.column("subgoal.done").to_pylist())
    assert done.sum() == sum(len(e["subgoals"]) for e in original)


def test_export_pads_configs_with_fewer_objects(tmp_path: Path) -> None:
    from pipelines.vine_data.episode import record_episode
    from pipelines.vine_data.lerobot_format import export_lerobot
    from pipelines.vine_data.plans import DemoPlan
    from sim.core.tasks import load_task

    plans = [
        DemoPlan(
            0, "plug_insertion", "strip3-flap-away-left", ("small", "round", "rectangular"), 0, 0
        ),
        DemoPlan(1, "plug_insertion", "strip2-left", ("small", "rectangular"), 1, 1),
    ]
    episodes = [record_episode(p, boxes="projection") for p in plans]
    info = export_lerobot(tmp_path, episodes, load_task("plug_insertion").robot.action_names)
    assert info["features"]["observation.objects"]["shape"] == [21]
    back = import_lerobot(tmp_path)
    assert back[1]["object_poses"].shape[1:] == (2, 7)
    np.testing.assert_array_equal(back[1]["object_poses"], episodes[1]["object_poses"])


def test_noise_injected_demonstrations_record_the_intent_and_what_was_tracked() -> None:
    from pipelines.vine_data.episode import record_episode
    from pipelines.vine_data.plans import NOISY_SEED_BASE, DemoPlan
    from sim.core.tasks import load_task

    order = ("small", "round", "rectangular")
    plan = DemoPlan(0, "plug_insertion", "strip3-flap-away-left", order, NOISY_SEED_BASE, 0)
    clean = record_episode(plan, "projection")
    noisy = record_episode(
        DemoPlan(0, plan.task, plan.config, order, NOISY_SEED_BASE, 0, action_noise=0.005),
        "projection",
    )
    limiter = load_task(plan.task).limiter

    def replay(episode: dict) -> np.ndarray:  # the targets the recorded actions alone give
        target, out = np.asarray(episode["qpos"][0], dtype=np.float64), []
        for action in episode["action"]:
            out.append(target.copy())
            target = limiter.limit(np.asarray(action, dtype=np.float64), target).arm_target
        return np.asarray(out)

    # clean: what was tracked is what the recorded actions give; noisy: it is not (the
    # recorded actions are the operator's intent, the noise went only to the arm)
    assert np.allclose(replay(clean), clean["arm_target"], atol=1e-5)
    gap = np.abs(replay(noisy) - noisy["arm_target"]).max()
    assert 0.003 < gap < 0.05, gap
    assert noisy["action_noise"] == 0.005 and clean["action_noise"] == 0.0
    assert plan.seed >= 500_000 > 449  # its own seeds, apart from the training demonstrations
