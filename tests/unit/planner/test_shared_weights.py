"""`make train` trains Chain's recipe once: Tree (the same data and losses) gets a copy."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from services.planner.engine.checkpoint import GRAMMAR, MANIFEST, TOKENIZER, WEIGHTS
from services.planner.train import train_one


def _finished(directory: Path, variant: str) -> None:
    directory.mkdir(parents=True)
    for name in (WEIGHTS, TOKENIZER, GRAMMAR):
        (directory / name).write_bytes(f"{variant} {name}".encode())
    manifest = {
        "variant": variant,
        "training": {"variant": variant, "seed": 0},
        "metrics": {"steps": 760},
        "provenance": {"command": "python -m services.planner.train"},
    }
    (directory / MANIFEST).write_text(json.dumps(manifest))


def _args(tmp_path: Path, backbone: str = "tiny") -> argparse.Namespace:
    return argparse.Namespace(
        data=tmp_path / "data",
        out=tmp_path / "ckpt",
        steps=None,
        seed=0,
        backbone=backbone,
        pretrained="smollm2",
        lora_rank=8,
        batch_size=None,
        device="cpu",
        refresh_grammar=False,
    )


def test_tree_takes_chains_weights_and_full_does_not(tmp_path: Path) -> None:
    data = tmp_path / "data" / "plug_insertion"
    data.mkdir(parents=True)
    (data / "sys2.jsonl").write_text("")
    args = _args(tmp_path)
    _finished(args.out / "plug_insertion-chain", "chain")
    metrics = train_one("plug_insertion", "tree", args)
    tree = args.out / "plug_insertion-tree"
    assert metrics == {"steps": 760}
    for name in (WEIGHTS, TOKENIZER, GRAMMAR):
        assert (tree / name).read_bytes() == f"chain {name}".encode()
    manifest = json.loads((tree / MANIFEST).read_text())
    assert manifest["variant"] == manifest["training"]["variant"] == "tree"
    assert manifest["weights_of"] == "plug_insertion-chain"
    from services.planner.train import _trained_twin

    assert _trained_twin("plug_insertion", "full", args.out) is None  # failures, value loss
    assert _trained_twin("plug_insertion", "chain", args.out) is None  # the first of its kind


def test_a_kept_checkpoint_of_another_backbone_is_neither_kept_nor_copied(tmp_path: Path) -> None:
    (tmp_path / "data" / "plug_insertion").mkdir(parents=True)
    (tmp_path / "data" / "plug_insertion" / "sys2.jsonl").write_text("")
    args = _args(tmp_path, backbone="pretrained-lora")
    _finished(args.out / "plug_insertion-chain", "chain")  # a tiny one (no "kind")
    with pytest.raises(SystemExit, match="holds a tiny planner"):
        train_one("plug_insertion", "chain", args)
    from services.planner.train import _trained_twin

    assert _trained_twin("plug_insertion", "tree", args.out, "pretrained-lora") is None
