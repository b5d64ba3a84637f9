"""A model with sliding-window attention layers (Gemma 3) on the transformers engine: its
rows are batched per prompt, never left-padded together, so prompts of different lengths,
some longer than the window, decode as each would alone; scoring stays exact past it."""

import pytest
import torch
import transformers

from services.llm.engine.generation import GenerationParams
from services.llm.engine.generator import TextGenerator, has_windowed_layers
from services.llm.engine.prompt_scoring import PromptScorer
from shared.llm_weights import cached_checkpoint, packaged_gguf
from shared.settings.llm import LLMServerSettings
from tests.support.tiny_llama import tiny_gemma3, tiny_llama


def test_windowed_layers_are_told_from_full_attention() -> None:
    assert has_windowed_layers(tiny_gemma3(64).config)
    assert not has_windowed_layers(tiny_llama().config)


def test_prompts_of_different_lengths_decode_as_each_alone() -> None:
    tokenizer = transformers.AutoTokenizer.from_pretrained(
        cached_checkpoint(packaged_gguf(), LLMServerSettings().cache_dir)
    )
    model = tiny_gemma3(len(tokenizer))
    engine = TextGenerator(model, tokenizer, prefix_cache_entries=16)
    assert engine.windowed and engine.prefix_cache.entries == 0
    prompts = [[5, 6, 7], [8, 9, 10, 11, 12, 13, 14], list(range(20, 32))]  # 3 to 3x window
    params = GenerationParams(n=2, temperature=0.0, max_tokens=6)
    result = engine.generate(prompts, params)
    for sample in result.samples:
        prompt = torch.tensor([prompts[sample.prompt_index]])
        with torch.inference_mode():
            alone = model.generate(
                prompt, max_new_tokens=6, do_sample=False, eos_token_id=None, pad_token_id=0
            )
        assert sample.token_ids == alone[0, prompt.shape[1] :].tolist()


@pytest.mark.parametrize("n", [1, 3])
def test_rows_of_each_prompt_stay_in_request_order(n: int) -> None:
    tokenizer = transformers.AutoTokenizer.from_pretrained(
        cached_checkpoint(packaged_gguf(), LLMServerSettings().cache_dir)
    )
    engine = TextGenerator(tiny_gemma3(len(tokenizer)), tokenizer)
    result = engine.generate([[5, 6], [7, 8, 9]], GenerationParams(n=n, max_tokens=2, seed=1))
    assert [(s.prompt_index, s.sample_index) for s in result.samples] == [
        (p, j) for p in range(2) for j in range(n)
    ]


def test_scoring_equals_a_plain_forward_past_the_window() -> None:
    tokenizer = transformers.AutoTokenizer.from_pretrained(
        cached_checkpoint(packaged_gguf(), LLMServerSettings().cache_dir)
    )
    model = tiny_gemma3(len(tokenizer))
    # A shared prefix three windows long, run in chunks shorter than the prompts.
    scorer = PromptScorer(TextGenerator(model, tokenizer), prefix_entries=0, tokens_per_forward=5)
    prompts = [[*range(10, 22), 40, 41], [*range(10, 22), 50]]
    for ids, score in zip(prompts, scorer.score(prompts, 0), strict=True):
        with torch.inference_mode():
            logprobs = model(input_ids=torch.tensor([ids])).logits.float().log_softmax(-1)[0]
        expected = logprobs[torch.arange(len(ids) - 1), torch.tensor(ids[1:])]
        assert score.token_logprobs[1:] == pytest.approx(expected.tolist(), abs=1e-4)
