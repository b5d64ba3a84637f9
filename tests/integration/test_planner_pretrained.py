"""System 2 on the real packaged SmolLM2-135M with LoRA adapters: the decoder loop reproduces
the model's own forward on its pretrained weights, and a short training run on the synthetic
traces lowers the LM loss and writes a checkpoint (the trained tensors only) that loads back
and reads V."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from services.planner.engine.checkpoint import WEIGHTS, load_checkpoint
from services.planner.engine.model.pretrained import LoraConfig, PretrainedLoraPlanner
from services.planner.engine.text.sequences import PlanContext
from services.planner.engine.text.tokenizer import PlannerTokenizer
from services.planner.engine.training.training import TrainingConfig, train_planner
from tests.unit.planner import synthetic

pytestmark = pytest.mark.integration


def test_smollm2_with_lora_is_the_models_forward_and_trains_into_a_small_checkpoint(
    tmp_path: Path,
) -> None:
    torch.set_num_threads(2)
    tok = PlannerTokenizer.from_sys2_rows(synthetic.rows(4))
    net = PretrainedLoraPlanner.build(LoraConfig(base="smollm2"), tok).eval()
    assert net.lm.config.model_type == "llama" and len(net.layers) == 30
    ids = torch.tensor([tok.encode(synthetic.INSTRUCTION + synthetic.START)[:40]])
    with torch.no_grad():
        ours, _ = net.hidden_states(ids)
        theirs = net.lm.model(inputs_embeds=net.token_embedding(ids)).last_hidden_state
    assert torch.allclose(ours, theirs, atol=1e-4)

    config = TrainingConfig(
        variant="full",
        steps=4,
        batch_size=4,
        learning_rate=3e-3,
        warmup_steps=1,
        log_every=2,
        context_length=160,
        holdout_fraction=0.0,
        backbone_kind="pretrained-lora",
        pretrained="smollm2",
        lora_rank=4,
    )
    data = synthetic.write(tmp_path / "sys2.jsonl", 4)
    result = train_planner(data, tmp_path / "run", config, progress=False)
    assert result.metrics["steps"] == 4
    assert result.metrics["train_lm_loss"] < result.metrics["first_lm_loss"]  # it learns
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["backbone"]["base"] == "smollm2"
    assert (tmp_path / "run" / WEIGHTS).stat().st_size < 10_000_000  # not the 135M body
    planner = load_checkpoint(tmp_path / "run")
    root = PlanContext(synthetic.INSTRUCTION, synthetic.START)
    values = planner.search_model().values(
        [(root.then("grasp(red block)"), synthetic.holding("red")), (root, synthetic.START)]
    )
    assert len(values) == 2 and all(0.0 < v < 1.0 for v in values)
