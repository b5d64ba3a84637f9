"""A checkpoint of another architecture served by a real LLM server process: a tiny
Gemma 3 (sliding-window layers) whose tokenizer has no chat template. Completions of
prompts of different lengths work; a conversation is refused with a 400 naming the model."""

from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import transformers

from shared.llm_weights import cached_checkpoint, packaged_gguf
from shared.settings.llm import LLMServerSettings
from tests.support.processes import start_app
from tests.support.timing import deadline_s
from tests.support.tiny_llama import tiny_gemma3

pytestmark = [pytest.mark.integration, pytest.mark.slow]


@pytest.fixture(scope="module")
def windowed_llm_url(log_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    folder = tmp_path_factory.mktemp("tiny-gemma3")
    tokenizer = transformers.AutoTokenizer.from_pretrained(
        cached_checkpoint(packaged_gguf(), LLMServerSettings().cache_dir)
    )
    tokenizer.chat_template = None  # a pretrained model's, as Gemma 3 270M's GGUF
    tokenizer.save_pretrained(folder)
    tiny_gemma3(len(tokenizer)).save_pretrained(folder)
    env = {
        "LLM_SERVER_CHECKPOINT_DIR": str(folder),
        "LLM_SERVER_MODEL_NAME": "tiny-gemma3",
        "LLM_SERVER_ADAPTERS": "{}",
    }
    process, url = start_app(
        "llm", "services.llm.app:create_app", log_dir / "windowed", env, timeout_s=300
    )
    yield url
    process.stop()


def test_prompts_of_different_lengths_complete_in_one_request(windowed_llm_url: str) -> None:
    prompts = ["A cup", "The robot walks to the kitchen table and looks at the red cup there"]
    response = httpx.post(
        f"{windowed_llm_url}/v1/completions",
        json={"prompt": prompts, "n": 2, "max_tokens": 5, "temperature": 0},
        timeout=deadline_s(120),
    )
    assert response.status_code == 200, response.text
    choices = response.json()["choices"]
    assert [c["index"] for c in choices] == [0, 1, 2, 3]
    assert choices[0]["text"] == choices[1]["text"]  # greedy: a prompt's rows agree


def test_a_conversation_is_refused_naming_the_model(windowed_llm_url: str) -> None:
    response = httpx.post(
        f"{windowed_llm_url}/v1/chat/completions",
        json={"messages": [{"role": "user", "content": "hello"}], "max_tokens": 4},
        timeout=deadline_s(60),
    )
    assert response.status_code == 400
    problem = response.json()
    assert problem["errors"][0]["field"] == "body.model"
    assert "tiny-gemma3" in problem["detail"] and "/v1/completions" in problem["detail"]
