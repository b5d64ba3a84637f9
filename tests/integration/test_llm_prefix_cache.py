"""Prefix caching on the real embedded model: prompts that extend earlier ones (CLARA's
follow-up prompts) reuse the earlier KV cache, and greedy decoding gives the same tokens as
a generator without the cache."""

import random

import pytest
import torch

from services.clara.engine.builtin_robots import BUILTIN_ROBOTS
from services.clara.engine.prompting import feasibility_prompt, reason_prompt, sampled_prompt
from services.llm.engine.generator import GenerationParams, TextGenerator
from shared.llm_weights import cached_checkpoint, packaged_gguf
from shared.models.clara import Scene
from shared.settings.llm import LLMServerSettings

pytestmark = pytest.mark.integration


def test_cached_and_uncached_generation_agree_token_for_token() -> None:
    torch.set_num_threads(2)
    checkpoint = cached_checkpoint(packaged_gguf(), LLMServerSettings().cache_dir)
    cached = TextGenerator.from_checkpoint(checkpoint, dtype=torch.float32)
    plain = TextGenerator(cached.model, cached.tokenizer, prefix_cache_entries=0)
    robot = BUILTIN_ROBOTS["tabletop"]
    scene = Scene(objects=["red block", "blue block", "green bowl"])
    rng = random.Random(3)
    samples = [sampled_prompt(robot, "put a block in the bowl", scene, rng) for _ in range(3)]
    feasibility = feasibility_prompt(samples[0], robot, "put a block in the bowl")
    params = GenerationParams(temperature=0.0, max_tokens=12, stop=("\n",), top_logprobs=2)
    calls = [samples, [feasibility], [reason_prompt(feasibility, " Yes")], samples[:1]]
    for prompts in calls:
        a, b = cached.generate(prompts, params), plain.generate(prompts, params)
        assert [s.token_ids for s in a.samples] == [s.token_ids for s in b.samples]
        for x, y in zip(a.samples, b.samples, strict=True):
            assert x.token_logprobs == pytest.approx(y.token_logprobs, abs=1e-3)
    assert cached.prefix_cache.hits >= 3  # the follow-ups and the repeated prompt reused it
    assert cached.prefix_cache.reused_tokens > 300
    assert plain.prefix_cache.hits == 0
