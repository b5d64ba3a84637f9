"""The plan-only probe (pipelines/planner_probe.py) on a tiny trained planner."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from pipelines.planner_probe import Scene, heldout_scenes, probe, successful_plans, summary
from services.planner.engine.search.tree_search import SearchParams
from services.planner.engine.training.training import train_planner
from tests.unit.planner import synthetic


def test_the_probe_plans_held_out_first_scenes_and_counts_demonstrated_plans(
    tmp_path: Path,
) -> None:
    data = synthetic.write(tmp_path / "sys2.jsonl", 10)
    config = replace(synthetic.tiny_config("full"), holdout_fraction=0.4)
    train_planner(data, tmp_path / "run", config, progress=False)
    assert successful_plans(data) == {"one": {("grasp(red block)", "place(red block, bowl)")}}
    scenes = heldout_scenes(tmp_path / "run", data)
    assert len(scenes) == 4 and all(s.text == synthetic.START for s in scenes)
    assert {s.episode for s in scenes} <= set(range(10)) and scenes[0].seed is None
    params = SearchParams(beam=2, proposals=2, iterations=3, fill=False)
    records = probe(tmp_path / "run", scenes, params, successful_plans(data), limit=3)
    assert len(records) == 3  # --limit: episodes per split
    for r in records:
        demonstrated = r["edges"] == ["grasp(red block)", "place(red block, bowl)"]
        assert r["demonstrated"] == (r["complete"] and demonstrated)
    seen = summary(records)["seen"]
    assert seen["episodes"] == 3 and seen["demonstrated"] == sum(r["demonstrated"] for r in records)
    # a scene of a config without demonstrations is never "demonstrated"
    other = [Scene("unseen", "two", 1, None, synthetic.INSTRUCTION, synthetic.START)]
    (record,) = probe(tmp_path / "run", other, params, successful_plans(data))
    assert record["split"] == "unseen" and record["demonstrated"] is False
