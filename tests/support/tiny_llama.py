"""Randomly initialised two-layer causal LMs, seeded, small enough for unit tests of
training, merging and serving code: a Llama (the packaged model's architecture) and a
Gemma 3 (one sliding-window layer, one full-attention layer)."""

from __future__ import annotations

from typing import Any

# Two layers, four heads over two KV heads, 32 wide: the shape both tiny models share.
_SIZES = dict(
    hidden_size=32,
    intermediate_size=64,
    num_hidden_layers=2,
    num_attention_heads=4,
    num_key_value_heads=2,
)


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
        **_SIZES,
        max_position_embeddings=max_position_embeddings,
        tie_word_embeddings=tie_word_embeddings,
    )
    torch.manual_seed(seed)
    return transformers.LlamaForCausalLM(config)


def tiny_gemma3(vocab_size: int = 64, sliding_window: int = 4, seed: int = 0) -> Any:
    import torch
    import transformers

    config = transformers.Gemma3TextConfig(
        vocab_size=vocab_size,
        **_SIZES,
        head_dim=8,
        sliding_window=sliding_window,
        layer_types=["sliding_attention", "full_attention"],
        max_position_embeddings=128,
    )
    torch.manual_seed(seed)
    return transformers.Gemma3ForCausalLM(config).eval()
