"""Weights of a pipeline's own reach its embedded llm service as that service's settings:
a checkpoint folder or a GGUF file, served alone, a GGUF under its file's stem."""

from pathlib import Path

import pytest

from pipelines.llm_endpoint import own_weights_env
from shared.settings.llm import LLMServerSettings


def _settings(env: dict[str, str], monkeypatch: pytest.MonkeyPatch) -> LLMServerSettings:
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    return LLMServerSettings()


def test_a_gguf_file_is_served_alone_under_its_stem(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    gguf = tmp_path / "gemma-3-270m-q4_k_m.gguf"
    settings = _settings(own_weights_env(gguf_path=gguf), monkeypatch)
    assert settings.gguf_path == gguf
    assert settings.model_name == "gemma-3-270m-q4_k_m"
    assert settings.adapters == {}
    assert settings.checkpoint_dir is None


def test_a_checkpoint_folder_is_served_alone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    settings = _settings(own_weights_env(checkpoint_dir=tmp_path), monkeypatch)
    assert settings.checkpoint_dir == tmp_path
    assert settings.adapters == {}
    assert settings.model_name == LLMServerSettings.model_fields["model_name"].default


def test_without_weights_of_its_own_the_service_keeps_its_defaults() -> None:
    assert own_weights_env() == {}


def test_a_folder_and_a_file_at_once_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="not both"):
        own_weights_env(checkpoint_dir=tmp_path, gguf_path=tmp_path / "m.gguf")
