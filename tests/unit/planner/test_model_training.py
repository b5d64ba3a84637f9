"""The backbone, its checkpoints and the training loop on a tiny synthetic D_sys2."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import torch

from services.planner.engine.checkpoint import load_checkpoint
from services.planner.engine.data.dataset import split_episodes, transitions_from_rows
from services.planner.engine.model.tiny import BackboneConfig, TinyCausalPlanner
from services.planner.engine.text.tokenizer import PlannerTokenizer
from services.planner.engine.training import training
from services.planner.engine.training.objective import LossWeights, planner_losses
from services.planner.engine.training.training import TrainingConfig, train_planner
from services.planner.engine.training.training_data import build_items, collate
from tests.unit.planner import synthetic

TINY = {"d_model": 32, "n_layers": 1, "n_heads": 2, "context_length": 160, "batch_size": 8}


def _tiny(vocab: int) -> TinyCausalPlanner:
    return TinyCausalPlanner(
        BackboneConfig(vocab, d_model=32, n_layers=2, n_heads=2, context_length=64)
    )


def test_config_rejects_bad_values_by_name() -> None:
    with pytest.raises(ValueError, match="n_heads"):
        BackboneConfig(10, d_model=30, n_heads=4)
    with pytest.raises(KeyError, match="known: chain, tree, full"):
        TrainingConfig(variant="forest")


def test_values_are_probabilities_and_the_cache_matches_a_full_forward() -> None:
    model = _tiny(20).eval()
    ids = torch.randint(0, 20, (2, 12))
    full = model(ids)
    assert full.logits.shape == (2, 12, 20) and full.values.shape == (2, 12)
    assert bool(((full.values > 0) & (full.values < 1)).all())
    head = model.forward_planner(ids[:, :7])
    step = model.forward_planner(ids[:, 7:9], head.cache)
    last = model.forward_planner(ids[:, 9:], step.cache)
    stitched = torch.cat([head.logits, step.logits, last.logits], dim=1)
    assert torch.allclose(stitched, full.logits, atol=1e-5)
    reordered = model.reorder_cache(head.cache, torch.tensor([1, 1]))
    again = model.forward_planner(ids[[1, 1], 7:8], reordered)
    assert torch.allclose(again.logits[0], again.logits[1], atol=1e-6)
    # the heads read only where a decoder reads them
    tail = model.forward_planner(ids[:, 9:], step.cache, last_only=True)
    assert tail.logits.shape == (2, 1, 20)
    assert torch.allclose(tail.logits[:, 0], full.logits[:, -1], atol=1e-5)
    assert torch.allclose(tail.values[:, 0], full.values[:, -1], atol=1e-5)
    blind = model.forward_planner(ids[:, 9:], step.cache, with_values=False)
    assert torch.allclose(blind.logits, last.logits) and bool(blind.values.isnan().all())


def test_a_tiny_model_overfits_the_synthetic_traces() -> None:
    transitions = transitions_from_rows(synthetic.rows(4))
    tok = PlannerTokenizer.from_sys2_rows(synthetic.rows(4))
    model = TinyCausalPlanner(
        BackboneConfig(len(tok), d_model=32, n_layers=1, n_heads=2, context_length=160)
    )
    target = TinyCausalPlanner(model.config).requires_grad_(False)
    batch = collate(build_items(transitions, tok, 160), tok.pad_id)
    optimizer = torch.optim.Adam(model.parameters(), lr=3e-3)
    history = []
    for _ in range(40):
        losses = planner_losses(model, target, batch, LossWeights())
        optimizer.zero_grad()
        losses.total.backward()
        optimizer.step()
        history.append((losses.lm.item(), losses.value.item()))
    assert history[-1][0] < 0.5 * history[0][0]
    assert history[-1][1] < history[0][1]


def _config(**overrides: object) -> TrainingConfig:
    base: dict[str, object] = {**TINY, "variant": "full", "steps": 6, "holdout_fraction": 0.25}
    return TrainingConfig(**{**base, **overrides})  # type: ignore[arg-type]


def test_training_writes_a_safe_checkpoint_and_held_out_metrics(tmp_path: Path) -> None:
    data = synthetic.write(tmp_path / "sys2.jsonl", 8)
    result = train_planner(data, tmp_path / "run", _config(), progress=False)
    m = result.metrics
    assert m["steps"] == 6 and m["train_episodes"] == 6
    assert m["heldout"]["episodes"] == 2 and m["heldout"]["value_accuracy"] is not None
    names = {p.name for p in (tmp_path / "run").iterdir()}
    assert {"manifest.json", "model.safetensors", "tokenizer.json", "grammar.json"} <= names
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["variant"] == "full" and manifest["metrics"]["steps"] == 6
    loaded = load_checkpoint(tmp_path / "run")
    ids = torch.tensor([loaded.tokenizer.encode(synthetic.START)[:20]])
    assert loaded.model(ids).values.shape == (1, 20)


def test_chain_and_tree_train_on_successes_without_the_value(tmp_path: Path) -> None:
    data = synthetic.write(tmp_path / "sys2.jsonl", 8)
    result = train_planner(
        data, tmp_path / "run", _config(variant="chain", steps=2), progress=False
    )
    train, _ = split_episodes(transitions_from_rows(synthetic.rows(8)), 0.25, seed=0)
    assert result.metrics["train_episodes"] == len({t.key for t in train if t.succeeded})
    assert result.metrics["train_value_loss"] == 0.0
    assert "value_accuracy" not in result.metrics["heldout"]


def _weights(directory: Path) -> dict[str, torch.Tensor]:
    return load_checkpoint(directory).model.state_dict()


def test_training_is_deterministic_and_resumes_where_it_stopped(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    data = synthetic.write(tmp_path / "sys2.jsonl", 8)
    config = _config(checkpoint_every=2)
    train_planner(data, tmp_path / "a", config, progress=False)
    real_step = training._train_step
    calls = {"n": 0}

    def interrupted(*args: Any, **kwargs: Any) -> Any:
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt
        return real_step(*args, **kwargs)

    monkeypatch.setattr(training, "_train_step", interrupted)
    with pytest.raises(KeyboardInterrupt):
        train_planner(data, tmp_path / "b", config, progress=False)
    monkeypatch.setattr(training, "_train_step", real_step)
    resumed = train_planner(data, tmp_path / "b", config, progress=False)
    assert resumed.metrics["resumed_at"] == 2
    a, b = _weights(tmp_path / "a"), _weights(tmp_path / "b")
    assert all(torch.equal(a[k], b[k]) for k in a)
    with pytest.raises(ValueError, match="another config"):
        train_planner(data, tmp_path / "b", _config(checkpoint_every=2, seed=1), progress=False)
