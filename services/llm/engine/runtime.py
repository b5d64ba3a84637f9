"""The loaded models of one LLM server process, built from its settings."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import torch

from services.llm.engine.embedder import TextEmbedder
from services.llm.engine.generator import TextGenerator
from services.llm.engine.prompt_scoring import PromptScorer
from shared.llm_weights import cached_checkpoint, packaged_embedding_model, packaged_gguf
from shared.settings.llm import LLMServerSettings

log = logging.getLogger(__name__)


def _cpu_has_bf16() -> bool:
    try:
        with open("/proc/cpuinfo") as f:
            flags = f.read()
    except OSError:
        return False
    return "amx_bf16" in flags or "avx512_bf16" in flags


def resolve_dtype(name: str) -> torch.dtype:
    """bfloat16 where the CPU has native bf16 matmul (AMX/AVX512-BF16): prefill and batched
    decoding are 2x faster there; float32 elsewhere, where bf16 is emulated and slow."""
    if name == "auto":
        return torch.bfloat16 if _cpu_has_bf16() else torch.float32
    return {"float32": torch.float32, "bfloat16": torch.bfloat16}[name]


@dataclass
class LLMRuntime:
    generator: TextGenerator
    scorer: PromptScorer
    embedder: TextEmbedder
    loaded_at: int

    @classmethod
    def load(cls, settings: LLMServerSettings) -> LLMRuntime:
        torch.set_num_threads(settings.torch_threads)
        started = time.perf_counter()
        gguf = settings.gguf_path or packaged_gguf()
        checkpoint = cached_checkpoint(gguf, settings.cache_dir)
        generator = TextGenerator.from_checkpoint(
            checkpoint,
            dtype=resolve_dtype(settings.dtype),
            max_batch_rows=settings.max_batch_rows,
            context_length=settings.context_length,
            prefix_cache_entries=settings.prefix_cache_entries,
        )
        # At most 8 shared prefixes (~12 MB of KV each at 250 tokens in float32), off with
        # the generator's prefix cache.
        scorer = PromptScorer(generator, prefix_entries=min(8, settings.prefix_cache_entries))
        embedder = TextEmbedder(packaged_embedding_model())
        log.info(
            "models loaded",
            extra={
                "seconds": round(time.perf_counter() - started, 2),
                "dtype": str(generator.model.dtype),
            },
        )
        return cls(
            generator=generator, scorer=scorer, embedder=embedder, loaded_at=int(time.time())
        )
