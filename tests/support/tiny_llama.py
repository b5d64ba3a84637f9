"""A randomly initialised two-layer Llama, seeded: a causal LM of the packaged model's
architecture small enough for unit tests of training, merging and serving code."""

from __future__ import annotations

from typing import Any


def tiny_llama(
    vocab_size: int = 64,
    max_position_embeddings: int = 128,
    tie_word_embeddings: bool = False,
    seed: int = 0,
) -> Any:
    import torch
    import transformers

    config = transformers.LlamaConfig(
        vocab_size=vocab_size,
        hidden_size=32,
        intermediate_size=64,
        num_hidden_layers=2,
        num_attention_heads=4,
        num_key_value_heads=2,
        max_position_embeddings=max_position_embeddings,
        tie_word_embeddings=tie_word_embeddings,
    )
    torch.manual_seed(seed)
    return transformers.LlamaForCausalLM(config)
