"""A randomly initialised two-layer Llama, seeded: a causal LM of the packaged model's
architecture small enough for unit tests of training, merging and serving code."""

from __future__ import annotations

from typing import Any


def tiny_llama() -> Any:
    import torch
    import transformers

    config = transformers.LlamaConfig(
        vocab_size=64,
        hidden_size=32,
        intermediate_size=64,
        num_hidden_layers=2,
        num_attention_heads=4,
        num_key_value_heads=2,
        max_position_embeddings=128,
    )
    torch.manual_seed(0)
    return transformers.LlamaForCausalLM(config)
