"""LLM_SERVER_CHECKPOINT_DIR: a transformers checkpoint folder (the adapted CLARA planner)
served instead of the packaged GGUF; a folder that is not one stops the start, naming it."""

from pathlib import Path

import pytest

from services.llm.engine.runtime import completion_checkpoint
from shared.llm_weights import ModelFilesMissing, cached_checkpoint, packaged_gguf
from shared.settings.llm import LLMServerSettings


def test_without_a_folder_the_packaged_model_is_served() -> None:
    settings = LLMServerSettings()
    assert completion_checkpoint(settings) == cached_checkpoint(packaged_gguf(), settings.cache_dir)


def test_a_checkpoint_folder_is_served_as_it_is() -> None:
    folder = cached_checkpoint(packaged_gguf(), LLMServerSettings().cache_dir)
    assert completion_checkpoint(LLMServerSettings(checkpoint_dir=folder)) == folder


def test_a_folder_that_is_no_checkpoint_stops_the_start_naming_it(tmp_path: Path) -> None:
    (tmp_path / "config.json").write_text("{}")
    with pytest.raises(ModelFilesMissing, match=r"missing tokenizer\.json") as caught:
        completion_checkpoint(LLMServerSettings(checkpoint_dir=tmp_path))
    assert str(tmp_path) in str(caught.value)
