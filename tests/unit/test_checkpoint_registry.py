"""The checkpoint search path: `make train`'s folder first, the committed one for the rest."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from shared.checkpoint_registry import CheckpointRegistry, UnknownCheckpoint
from shared.problem import problem_from_domain
from shared.settings.planner import PlannerSettings


def _checkpoint(folder: Path, name: str, marker: str) -> Path:
    path = folder / name
    path.mkdir(parents=True)
    (path / "manifest.json").write_text(json.dumps({"marker": marker}))
    return path


def _registry(directories: list[Path]) -> CheckpointRegistry[Path]:
    return CheckpointRegistry(
        directories, names=("chain", "full"), loader=lambda p: p, noun="planner", separator="/"
    )


def test_each_checkpoint_comes_from_the_first_folder_that_holds_it(tmp_path: Path) -> None:
    trained, committed = tmp_path / "trained", tmp_path / "committed"
    own_chain = _checkpoint(trained, "plug-chain", "trained")
    _checkpoint(committed, "plug-chain", "committed")
    committed_full = _checkpoint(committed, "plug-full", "committed")
    (trained / "plug-full").mkdir()  # a training run that died before its manifest

    registry = _registry([trained, committed])

    assert registry.available() == ["plug/chain", "plug/full"]
    assert registry.get("plug", "chain") == own_chain
    assert registry.manifests[("plug", "chain")]["marker"] == "trained"
    assert registry.get("plug", "full") == committed_full


def test_a_missing_folder_is_skipped_and_an_unknown_checkpoint_is_a_404(tmp_path: Path) -> None:
    registry = _registry([tmp_path / "not-trained-yet", tmp_path / "empty"])
    assert registry.available() == []
    with pytest.raises(UnknownCheckpoint) as raised:
        registry.require("plug", "full")
    assert problem_from_domain(raised.value).status == 404
    assert "none (run `make train`)" in raised.value.message


def test_settings_search_the_trained_folder_then_the_committed_one(tmp_path: Path) -> None:
    settings = PlannerSettings(checkpoint_dir=tmp_path)
    assert settings.checkpoint_dirs[0] == tmp_path
    assert settings.checkpoint_dirs[1].parts[-3:] == ("models", "vine", "planner")
    alone = PlannerSettings(checkpoint_dir=tmp_path, committed_checkpoint_dir="")
    assert alone.checkpoint_dirs == [tmp_path]
