"""The loaded models of one LLM server process, built from its settings: the completion
model on the engine `LLM_SERVER_ENGINE` names (a registry: CTranslate2 or transformers),
each LoRA adapter of `LLM_SERVER_ADAPTERS` merged into it as a completion model of its own
(engine/adapters.py), and the embedding model they all share."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import torch

from services.llm.engine.adapters import merged_checkpoint
from services.llm.engine.embedder import TextEmbedder
from services.llm.engine.text_engine import PromptScoring, TextEngine
from shared.cpu_features import cpu_has_bf16
from shared.llm_weights import (
    ModelFilesMissing,
    cached_checkpoint,
    packaged_embedding_model,
    packaged_gguf,
)
from shared.settings.llm import LLMServerSettings

log = logging.getLogger(__name__)


def resolve_dtype(name: str) -> torch.dtype:
    """bfloat16 where the CPU has native bf16 matmul (AMX/AVX512-BF16): prefill and batched
    decoding are 2x faster there; float32 elsewhere, where bf16 is emulated and slow."""
    if name == "auto":
        return torch.bfloat16 if cpu_has_bf16() else torch.float32
    return {"float32": torch.float32, "bfloat16": torch.bfloat16}[name]


def _transformers(
    settings: LLMServerSettings, checkpoint: Path
) -> tuple[TextEngine, PromptScoring]:
    from services.llm.engine.generator import TextGenerator
    from services.llm.engine.prompt_scoring import PromptScorer

    generator = TextGenerator.from_checkpoint(
        checkpoint,
        dtype=resolve_dtype(settings.dtype),
        max_batch_rows=settings.max_batch_rows,
        context_length=settings.context_length,
        prefix_cache_entries=settings.prefix_cache_entries,
    )
    # At most 8 shared prefixes (~12 MB of KV each at 250 tokens in float32), off with
    # the generator's prefix cache (which a model with windowed layers has off).
    scorer = PromptScorer(generator, prefix_entries=min(8, generator.prefix_cache.entries))
    return generator, scorer


def _ctranslate2(settings: LLMServerSettings, checkpoint: Path) -> tuple[TextEngine, PromptScoring]:
    from services.llm.engine.ct2_conversion import converted_model
    from services.llm.engine.ct2_generator import Ct2Generator
    from services.llm.engine.ct2_scoring import Ct2Scorer

    folder = converted_model(checkpoint, settings.cache_dir, settings.ct2_quantization)
    generator = Ct2Generator.from_converted(
        folder,
        checkpoint,
        compute_type=settings.ct2_quantization,
        threads=max(1, settings.torch_threads // settings.ct2_replicas),
        replicas=settings.ct2_replicas,
        max_batch_rows=settings.max_batch_rows,
        context_length=settings.context_length,
    )
    return generator, Ct2Scorer(generator)


EngineLoader = Callable[[LLMServerSettings, Path], tuple[TextEngine, PromptScoring]]
ENGINES: dict[str, EngineLoader] = {"ctranslate2": _ctranslate2, "transformers": _transformers}


class UnknownEngine(ValueError):
    def __init__(self, name: str) -> None:
        super().__init__(f"unknown LLM engine {name!r}; known: {', '.join(sorted(ENGINES))}")


def completion_checkpoint(settings: LLMServerSettings) -> Path:
    """The transformers checkpoint to serve: `checkpoint_dir` when set (checked here, so a
    wrong path stops the server at start), else the GGUF converted into the cache."""
    if settings.checkpoint_dir is not None:
        folder = settings.checkpoint_dir
        missing = [f for f in ("config.json", "tokenizer.json") if not (folder / f).is_file()]
        if missing:
            raise ModelFilesMissing(
                f"LLM_SERVER_CHECKPOINT_DIR {folder} is not a transformers checkpoint "
                f"(missing {', '.join(missing)})"
            )
        return folder
    return cached_checkpoint(settings.gguf_path or packaged_gguf(), settings.cache_dir)


@dataclass(frozen=True)
class CompletionModel:
    """One served completion model: its id in /v1/models, its engine and its scorer; the
    adapter it was merged from, if any."""

    name: str
    generator: TextEngine
    scorer: PromptScoring
    adapter: str | None = None


def load_engine(
    settings: LLMServerSettings, checkpoint: Path | None = None
) -> tuple[TextEngine, PromptScoring]:
    """A checkpoint (the settings' base by default) on the settings' engine, converting its
    weights on first use."""
    if settings.engine not in ENGINES:
        raise UnknownEngine(settings.engine)
    engines = ENGINES[settings.engine](settings, checkpoint or completion_checkpoint(settings))
    # After the load: CTranslate2 sets the OpenMP thread count to its own per replica, which
    # the embedding model (torch) would otherwise inherit.
    torch.set_num_threads(settings.torch_threads)
    return engines


def load_completion_models(settings: LLMServerSettings) -> dict[str, CompletionModel]:
    """The base model first (the default of a request without `model`), then the adapters."""
    if settings.engine not in ENGINES:
        raise UnknownEngine(settings.engine)
    base = completion_checkpoint(settings)
    models = {
        settings.model_name: CompletionModel(settings.model_name, *load_engine(settings, base))
    }
    for name, folder in settings.adapters.items():
        merged = merged_checkpoint(name, folder, base, settings.cache_dir)
        models[name] = CompletionModel(name, *load_engine(settings, merged), adapter=str(folder))
    return models


@dataclass
class LLMRuntime:
    completions: dict[str, CompletionModel]
    embedder: TextEmbedder
    loaded_at: int
    default_model: str

    @classmethod
    def load(cls, settings: LLMServerSettings) -> LLMRuntime:
        started = time.perf_counter()
        completions = load_completion_models(settings)
        embedder = TextEmbedder(packaged_embedding_model())
        log.info(
            "models loaded",
            extra={
                "seconds": round(time.perf_counter() - started, 2),
                "engine": settings.engine,
                "completion_models": list(completions),
            },
        )
        return cls(
            completions=completions,
            embedder=embedder,
            loaded_at=int(time.time()),
            default_model=settings.model_name,
        )

    @property
    def default(self) -> CompletionModel:
        return self.completions[self.default_model]
