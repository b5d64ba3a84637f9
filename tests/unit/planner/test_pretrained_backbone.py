"""The pretrained-LM backbone with LoRA adapters (pretrained.py), on small randomly initialised
Llama-family models saved as local transformers checkpoints: its decoder loop is the
model's own forward, its cache decodes like a full pass, only the trained tensors are
saved, and it learns the synthetic task well enough to plan with. The packaged SmolLM2 is
exercised in tests/integration/test_planner_pretrained.py."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest
import torch
from tokenizers import Tokenizer, models, pre_tokenizers
from transformers import (
    LlamaConfig,
    LlamaForCausalLM,
    PreTrainedTokenizerFast,
    Qwen2Config,
    Qwen2ForCausalLM,
)

from services.planner.engine.checkpoint import load_checkpoint
from services.planner.engine.model.pretrained import LoraConfig, PretrainedLoraPlanner
from services.planner.engine.search.tree_search import SearchParams, search
from services.planner.engine.text.sequences import PlanContext
from services.planner.engine.text.tokenizer import PlannerTokenizer
from services.planner.engine.training.expectile_loss import ema_update
from services.planner.engine.training.training import train_planner
from tests.unit.planner import synthetic

SMALL = {
    "hidden_size": 64,
    "intermediate_size": 128,
    "num_hidden_layers": 2,
    "num_attention_heads": 4,
    "num_key_value_heads": 2,  # grouped-query attention, as in SmolLM2
    "max_position_embeddings": 512,
}


def _lm(kind: str = "llama") -> Any:
    torch.manual_seed(1)
    if kind == "qwen2":  # biased q/k/v projections
        return Qwen2ForCausalLM(Qwen2Config(vocab_size=120, **SMALL)).eval()
    return LlamaForCausalLM(LlamaConfig(vocab_size=120, **SMALL)).eval()


def _net(kind: str = "llama", vocab: int = 40) -> PretrainedLoraPlanner:
    return PretrainedLoraPlanner(LoraConfig(base="unused", vocab_size=vocab), _lm(kind)).eval()


def _saved_base(folder: Path) -> Path:
    """A local transformers checkpoint with a word-level tokenizer of the synthetic texts."""
    words = sorted({w for r in synthetic.rows(6) for v in r.values() for w in str(v).split()})
    vocab = {"<unk>": 0, **{w: i + 1 for i, w in enumerate(words)}}
    backend = Tokenizer(models.WordLevel(vocab, unk_token="<unk>"))
    backend.pre_tokenizer = pre_tokenizers.WhitespaceSplit()
    PreTrainedTokenizerFast(tokenizer_object=backend, unk_token="<unk>").save_pretrained(folder)
    torch.manual_seed(1)
    config = LlamaConfig(vocab_size=len(vocab), **SMALL)
    LlamaForCausalLM(config).save_pretrained(folder)
    return folder


@pytest.mark.parametrize("kind", ["llama", "qwen2"])
def test_the_decoder_loop_is_the_models_own_forward(kind: str) -> None:
    net = _net(kind)
    ids = torch.randint(0, 40, (2, 11))
    embedded = net.token_embedding(ids)
    ours, _ = net.hidden_states(ids)
    theirs = net.lm.model(inputs_embeds=embedded).last_hidden_state
    assert torch.allclose(ours, theirs, atol=1e-5)  # adapters start at zero
    for adapters in net.adapters:
        for adapter in adapters.values():  # type: ignore[attr-defined]
            torch.nn.init.normal_(adapter.up.weight, std=0.1)
    adapted, _ = net.hidden_states(ids)
    assert (adapted - theirs).abs().max() > 1e-2


def test_incremental_and_padded_decoding_match_a_full_pass() -> None:
    net = _net()
    ids = torch.randint(0, 40, (2, 12))
    full = net(ids)
    head = net.forward_planner(ids[:, :7])
    step = net.forward_planner(ids[:, 7:9], head.cache)
    last = net.forward_planner(ids[:, 9:], step.cache)
    stitched = torch.cat([head.logits, step.logits, last.logits], dim=1)
    assert torch.allclose(stitched, full.logits, atol=1e-4)
    assert torch.allclose(last.values, full.values[:, 9:], atol=1e-5)
    short, long = ids[:1, :4], ids[1:, :6]
    batch = torch.cat([torch.cat([torch.zeros(1, 2, dtype=torch.long), short], 1), long])
    key_mask = torch.tensor([[False, False, True, True, True, True], [True] * 6])
    positions = torch.tensor([[0, 0, 0, 1, 2, 3], [0, 1, 2, 3, 4, 5]])
    out = net.forward_planner(batch, positions=positions, key_mask=key_mask)
    assert torch.allclose(out.logits[0, -1], net(short).logits[0, -1], atol=1e-4)
    rows = net.cache_rows(out.cache, key_mask)
    # each kept prompt continued by two rows, stored once (grouped-query heads included)
    shared = net.share_prompts(rows, 2)
    after = ids[[0, 0, 1, 1], 6:7] + torch.tensor([[0], [1], [0], [1]])
    again = net.forward_planner(
        after,
        shared,
        positions=torch.tensor([[4], [4], [6], [6]]),
        key_mask=torch.ones(4, 1, dtype=torch.bool),
    )
    prompts = [short, short, long, long]
    for r in range(4):
        alone = net(torch.cat([prompts[r], after[r : r + 1]], 1)).logits[0, -1]
        assert torch.allclose(again.logits[r, -1], alone, atol=1e-4)
    # beams take one another's rows within their group, and go on from there
    moved = net.reorder_cache(again.cache, torch.tensor([1, 1, 2, 2]))
    on = net.forward_planner(
        ids[:, 7:8].repeat_interleave(2, 0),
        moved,
        positions=torch.tensor([[5], [5], [7], [7]]),
        key_mask=torch.ones(4, 2, dtype=torch.bool),
    )
    for r, source in enumerate([1, 1, 2, 2]):
        fed = ids[r // 2 : r // 2 + 1, 7:8]
        seq = torch.cat([prompts[source], after[source : source + 1], fed], 1)
        assert torch.allclose(on.logits[r, -1], net(seq).logits[0, -1], atol=1e-4)


def test_only_the_trained_tensors_are_parameters_and_copies_share_the_body() -> None:
    net = _net()
    names = {n.split(".")[0] for n, _ in net.named_parameters()}
    assert names == {"token_embedding", "lm_head", "value_head", "adapters"}
    assert not any(k.startswith("_lm") for k in net.state_dict())
    target = copy.deepcopy(net).requires_grad_(False)
    assert target.lm is net.lm
    assert all(p.requires_grad for p in net.parameters())
    with torch.no_grad():
        net.lm_head.weight.add_(1.0)
    ema_update(target, net, 0.5)
    assert not torch.equal(target.lm_head.weight, net.lm_head.weight)


def test_the_vocabulary_starts_from_the_lms_embeddings(tmp_path: Path) -> None:
    base = _saved_base(tmp_path / "base")
    tok = PlannerTokenizer.from_sys2_rows(synthetic.rows(4))
    net = PretrainedLoraPlanner.build(LoraConfig(base=str(base)), tok)
    lm_tok = PreTrainedTokenizerFast.from_pretrained(base)
    table = net.lm.get_input_embeddings().weight
    word = next(w for w in tok.vocabulary if w.strip() and w.strip() in lm_tok.get_vocab())
    expected = table[lm_tok.encode(word, add_special_tokens=False)].mean(0)
    assert torch.allclose(net.token_embedding.weight[tok.ids[word]], expected)
    assert torch.equal(net.lm_head.weight, net.token_embedding.weight)


def test_config_and_base_are_validated_by_name(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="rank"):
        LoraConfig(rank=0)
    with pytest.raises(ValueError, match="targets"):
        LoraConfig(targets=("gate_proj",))
    with pytest.raises(ValueError, match=r"no config\.json"):
        PretrainedLoraPlanner.build(LoraConfig(base=str(tmp_path)), PlannerTokenizer.build([]))


def test_trained_with_lora_full_plans_the_branch_that_succeeded(tmp_path: Path) -> None:
    """The synthetic task of test_tree_search, learned through the adapters, the new
    vocabulary and the heads on a frozen (random) body; the checkpoint holds only those and
    loads back onto the base named in its manifest."""
    base = _saved_base(tmp_path / "base")
    data = synthetic.write(tmp_path / "sys2.jsonl", 6)
    config = synthetic.tiny_config("full")
    config = type(config)(
        **{
            **config.identity(),
            "backbone_kind": "pretrained-lora",
            "pretrained": str(base),
            "lora_rank": 4,
            "steps": 150,
        }
    )
    result = train_planner(data, tmp_path / "run", config, progress=False)
    assert result.metrics["train_lm_loss"] < 0.3 * result.metrics["first_lm_loss"]
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["backbone"]["kind"] == "pretrained-lora"
    assert manifest["backbone"]["base"] == str(base)
    planner = load_checkpoint(tmp_path / "run")
    assert isinstance(planner.model, PretrainedLoraPlanner)
    model = planner.search_model(max_node_tokens=64)
    root = PlanContext(synthetic.INSTRUCTION, synthetic.START)
    red, blue = model.values(
        [
            (root.then("grasp(red block)"), synthetic.holding("red")),
            (root.then("grasp(blue block)"), synthetic.holding("blue")),
        ]
    )
    assert red > 0.5 > blue
    plan = search(
        model,
        planner.grammar,
        synthetic.INSTRUCTION,
        synthetic.START,
        variant="full",
        params=SearchParams(beam=2, proposals=2, iterations=3),
    )
    assert plan.edges[0] == "grasp(red block)"
