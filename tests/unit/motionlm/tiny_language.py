"""A tiny causal LM and tokenizer for the language-model tests: a byte-level tokenizer (256
byte tokens, no merges, so any text encodes) with the ChatML template of SmolLM2, and a
2-layer Llama of width 32, so no real model is loaded."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from tokenizers import Tokenizer, decoders, models, pre_tokenizers
from transformers import PreTrainedTokenizerFast

from services.motionlm.engine.data.corpus import ClipRecord, Conversation, Turn
from services.motionlm.engine.language.backbone import LanguageModel, extend_model
from services.motionlm.engine.language.corpus_codes import CorpusCodes
from services.motionlm.engine.language.training_examples import ExampleSource
from services.motionlm.engine.language.vocabulary import VocabularyConfig
from tests.support.tiny_llama import tiny_llama

CHATML = (
    "{% for message in messages %}{{'<|im_start|>' + message['role'] + '\n' + "
    "message['content'] + '<|im_end|>' + '\n'}}{% endfor %}"
    "{% if add_generation_prompt %}{{ '<|im_start|>assistant\n' }}{% endif %}"
)
K, D = 16, 3  # a small codebook and depth keep sequences short


@pytest.fixture(autouse=True)
def one_thread() -> Iterator[None]:
    """Tiny models run fastest on one thread, and the machine is shared."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def tiny_tokenizer() -> Any:
    alphabet = pre_tokenizers.ByteLevel.alphabet()
    vocab = {ch: i for i, ch in enumerate(sorted(alphabet))}
    backend = Tokenizer(models.BPE(vocab=vocab, merges=[]))
    backend.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False)
    backend.decoder = decoders.ByteLevel()
    tokenizer = PreTrainedTokenizerFast(tokenizer_object=backend)
    tokenizer.add_special_tokens(
        {"eos_token": "<|im_end|>", "bos_token": "<|im_start|>", "pad_token": "<|im_end|>"}
    )
    tokenizer.chat_template = CHATML
    return tokenizer


def tiny_model(vocab_size: int, seed: int = 0) -> Any:
    return tiny_llama(
        vocab_size, max_position_embeddings=2048, tie_word_embeddings=True, seed=seed
    ).eval()


def tiny_language_model(seed: int = 0, k: int = K, d: int = D) -> LanguageModel:
    tokenizer = tiny_tokenizer()
    model = tiny_model(len(tokenizer), seed)
    vocab = extend_model(model, tokenizer, VocabularyConfig(k, d), seed)
    return LanguageModel(model, tokenizer, vocab, "chat", base="tiny")


def saved_tiny_base(folder: Path) -> Path:
    """The tiny LM and tokenizer as a transformers folder (a `base` for build_language_model)."""
    tokenizer = tiny_tokenizer()
    tiny_model(len(tokenizer)).save_pretrained(folder)
    tokenizer.save_pretrained(folder)
    return folder


def tiny_source(n: int = 6, steps: int = 6) -> ExampleSource:
    rng = np.random.default_rng(0)
    clips = [
        ClipRecord(
            f"c{i}", "greet", "calm", "shy", "facing", i, 4 * steps, (f"pair {i} waves",), "a"
        )
        for i in range(n)
    ]
    # A learnable structure: each clip's codes repeat one pattern per person.
    codes = np.stack([np.tile(rng.integers(0, K, (2, 1, D)), (1, steps, 1)) for _ in range(n)])
    flat = codes.transpose(0, 2, 1, 3).reshape(-1, 2, D).astype(np.int16)
    offsets = np.arange(n + 1, dtype=np.int64) * steps
    conversations = [
        Conversation(
            "v0",
            "editing",
            (
                Turn("user", "Two friends are in a park, <motion:c0>."),
                Turn("assistant", "pair 0 waves"),
                Turn("user", "Make one person shy."),
                Turn("assistant", "Sure, <motion:c1>"),
            ),
        )
    ]
    return ExampleSource(
        clips, CorpusCodes(flat, offsets, [c.clip_id for c in clips]), conversations
    )
