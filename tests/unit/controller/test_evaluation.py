"""The closed-loop evaluation's episode lists and its summary."""

from __future__ import annotations

from pathlib import Path

from pipelines.vine_data.plans import DEFAULT_EPISODES, DEVELOPMENT_SEED_BASE, EVALUATION_SEED_BASE
from pipelines.vine_eval.__main__ import cell_specs
from pipelines.vine_eval.report import summarise, write_results


def test_cells_are_paired_and_their_seeds_disjoint_from_training() -> None:
    specs = cell_specs("plug_insertion", "unseen", 6, ["flat", "full"])
    flat = [(s.config, s.seed) for s in specs if s.method == "flat"]
    full = [(s.config, s.seed) for s in specs if s.method == "full"]
    assert flat == full and len(flat) == 6  # every method on the same episodes
    assert (
        min(seed for _, seed in flat) >= EVALUATION_SEED_BASE > DEFAULT_EPISODES["plug_insertion"]
    )
    assert {c for c, _ in flat} == {
        "unseen-charger-placement",
        "unseen-strip-colour",
        "unseen-charger-shape",
    }
    seen = cell_specs("plug_insertion", "seen", 6, ["flat"])
    assert not {s.seed for s in seen} & {seed for _, seed in flat}
    assert all(not c.config.startswith("unseen") for c in seen)
    # the development block: the same configs, seeds of neither training nor evaluation
    every = [
        s.seed
        for task in ("plug_insertion", "drawer_packing")
        for split in ("seen", "unseen")
        for s in cell_specs(task, split, 1000, ["flat"])
    ]
    development = cell_specs("plug_insertion", "unseen", 6, ["flat"], seeds="development")
    assert [s.config for s in development] == [c for c, _ in flat]
    assert min(s.seed for s in development) >= DEVELOPMENT_SEED_BASE > max(every)
    beam_only = cell_specs("plug_insertion", "unseen", 1, ["full"], fill=False)[0]
    assert beam_only.key.split("/")[3] == "K3-beam-only" and not beam_only.fill


def _record(method: str, success: bool, k: int = 3, split: str = "unseen") -> dict:
    return {
        "key": f"{method}{k}{success}{split}",
        "task": "plug_insertion",
        "split": split,
        "method": method,
        "proposals": k,
        "success": success,
        "plan_latency_s": 2.0,
        "ticks": 100,
        "replans": 0,
    }


def test_the_summary_counts_successes_per_cell_and_the_k_curve(tmp_path: Path) -> None:
    records = [
        _record("full", True),
        _record("full", False),
        _record("flat", False),
        _record("full", True, k=1),
        _record("chain", True, split="seen"),
    ]
    summary = summarise(records)
    full = summary["table"]["plug_insertion"]["unseen"]["full"]
    assert (full["successes"], full["episodes"], full["success_rate"]) == (1, 2, 0.5)
    assert [p["K"] for p in summary["k_curve"]] == [1, 3]
    out = tmp_path / "eval"
    out.mkdir()
    table = write_results(records, out)
    assert "| full |" in table and (tmp_path / "vine_eval.json").exists()
    assert (out / "k_curve.png").stat().st_size > 0


def test_another_draw_keeps_the_episode_and_changes_only_system_1_s_stream() -> None:
    first = cell_specs("drawer_packing", "unseen", 2, ["full"])
    again = cell_specs("drawer_packing", "unseen", 2, ["full"], draw=1)
    assert [(s.config, s.seed) for s in again] == [(s.config, s.seed) for s in first]
    assert all(s.execution_seed == s.seed for s in first)  # the default: as before
    pairs = zip(first, again, strict=True)
    assert all(a.key == f.key.replace("/K3/", "/K3-draw-1/") for f, a in pairs)
    streams = {s.execution_seed for s in first} | {s.execution_seed for s in again}
    assert len(streams) == 4  # no two draws of any episode share a stream


def test_a_plan_selection_keeps_the_episodes_and_is_in_the_key() -> None:
    first = cell_specs("plug_insertion", "seen", 2, ["full"])
    weakest = cell_specs("plug_insertion", "seen", 2, ["full"], selection="weakest")
    assert [(s.config, s.seed, s.execution_seed) for s in weakest] == [
        (s.config, s.seed, s.execution_seed) for s in first
    ]
    pairs = zip(first, weakest, strict=True)
    assert all(w.key == f.key.replace("/K3/", "/K3-select-weakest/") for f, w in pairs)
    assert all(s.selection == "q" for s in first)  # the default: Algorithm 1's line 8
