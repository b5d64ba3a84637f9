"""LoRA adapters served as models of their own (services/llm/engine/adapters.py): what the
CLARA planner's training writes merges into its base to the same outputs as the adapter
wrapped live; the merge is cached and redone when the adapter changes; a broken adapter
or a bad id stops the start, naming it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from pydantic import ValidationError

from pipelines.clara_planner.train import write_adapter
from services.llm.engine.adapters import AdapterInvalid, merged_checkpoint
from shared.llm_weights import packaged_embedding_model
from shared.settings.llm import LLMServerSettings
from tests.support.tiny_llama import tiny_llama

transformers = pytest.importorskip("transformers")
peft = pytest.importorskip("peft")


def _tiny_base(folder: Path) -> Path:
    tiny_llama().save_pretrained(folder)
    # Any tokenizer makes the folder a servable checkpoint; the packaged embedding model's
    # is always installed.
    transformers.AutoTokenizer.from_pretrained(packaged_embedding_model()).save_pretrained(folder)
    return folder


def _adapted(base: Path) -> torch.nn.Module:
    model = transformers.AutoModelForCausalLM.from_pretrained(base)
    config = peft.LoraConfig(
        r=4, lora_alpha=8, target_modules=["q_proj", "v_proj", "down_proj"], task_type="CAUSAL_LM"
    )
    wrapped = peft.get_peft_model(model, config)
    torch.manual_seed(1)
    for name, parameter in wrapped.named_parameters():
        if "lora_B" in name:  # peft starts B at zero, which would merge to the base itself
            torch.nn.init.normal_(parameter, std=0.2)
    return wrapped.eval()


def test_the_written_adapter_merges_to_the_live_adapters_outputs(tmp_path: Path) -> None:
    base = _tiny_base(tmp_path / "base")
    live = _adapted(base)
    write_adapter(live, base.name, tmp_path / "planner", {"steps": 1})
    written = json.loads((tmp_path / "planner" / "adapter_config.json").read_text())
    assert written["base_model_name_or_path"] == "base"  # not a local path
    merged = merged_checkpoint("planner", tmp_path / "planner", base, tmp_path / "cache")
    served = transformers.AutoModelForCausalLM.from_pretrained(merged).eval()
    plain = transformers.AutoModelForCausalLM.from_pretrained(base).eval()
    ids = torch.tensor([[3, 17, 9, 40, 2, 11]])
    with torch.no_grad():
        expected, got, untouched = live(ids).logits, served(ids).logits, plain(ids).logits
    torch.testing.assert_close(got, expected, atol=2e-3, rtol=1e-3)  # float16 adapter
    assert (got - untouched).abs().max() > 0.05


def test_the_merge_is_cached_and_redone_for_another_adapter(tmp_path: Path) -> None:
    base = _tiny_base(tmp_path / "base")
    write_adapter(_adapted(base), base.name, tmp_path / "planner", {})
    first = merged_checkpoint("planner", tmp_path / "planner", base, tmp_path / "cache")
    stamp = (first / "model.safetensors").stat().st_mtime_ns
    again = merged_checkpoint("planner", tmp_path / "planner", base, tmp_path / "cache")
    assert again == first and (again / "model.safetensors").stat().st_mtime_ns == stamp
    retrained = _adapted(base)
    for name, parameter in retrained.named_parameters():
        if "lora_B" in name:
            parameter.data.mul_(2)
    write_adapter(retrained, base.name, tmp_path / "planner", {})
    assert merged_checkpoint("planner", tmp_path / "planner", base, tmp_path / "cache") != first


def test_a_broken_adapter_stops_the_start_naming_it(tmp_path: Path) -> None:
    base = _tiny_base(tmp_path / "base")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(AdapterInvalid, match=r"missing adapter_config\.json") as caught:
        merged_checkpoint("planner", empty, base, tmp_path / "cache")
    assert str(empty) in str(caught.value)
    write_adapter(_adapted(base), base.name, tmp_path / "planner", {})
    other = _tiny_base(tmp_path / "other")
    config = json.loads((other / "config.json").read_text())
    config.update(hidden_size=48, intermediate_size=96)
    (other / "config.json").write_text(json.dumps(config))
    transformers.LlamaForCausalLM(transformers.LlamaConfig(**config)).save_pretrained(other)
    with pytest.raises(AdapterInvalid, match="does not fit"):
        merged_checkpoint("planner", tmp_path / "planner", other, tmp_path / "cache")


@pytest.mark.parametrize("name", ["SmolLM2-135M-Instruct", "all-MiniLM-L6-v2", "a b", ""])
def test_an_adapter_id_must_be_a_plain_new_name(name: str) -> None:
    with pytest.raises(ValidationError, match="adapter id"):
        LLMServerSettings(adapters={name: Path("anywhere")})
