"""Batched text generation with a shared prefill.

All samples of a request are decoded in one batch (the `n` samples of CLARA's context
sampling cost about one forward per token, not n). Identical prompts are prefilled once and
their KV cache rows repeated. Different prompts are prefilled one by one and their caches
left-padded into one decode batch: prefill is compute-bound on a CPU, and padding every
prompt to the longest (CLARA's context samples differ by up to 2x in length) wasted a third
of it; a batch whose prompts are equally long is prefilled in one forward. Rows
that finish (EOS, stop string, length) leave the batch so the rest decode at full speed.
A model with sliding-window attention layers (Gemma 3) keeps a cache whose windowed
layers can be neither left-padded nor extended from a stored prefix: its rows are batched
per prompt (the `n` samples of one prompt still share a prefill) and no prefix is cached.
One generation runs at a time (a lock), so concurrent requests never share a cache or RNG.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from transformers import DynamicCache

from services.llm.engine.generation import (
    GenerationCancelled,
    GenerationParams,
    GenerationResult,
    PromptTooLong,
    Sample,
    UnknownTokenId,
)
from services.llm.engine.prefix_cache import PrefixCache
from services.llm.engine.sampling import request_generator, sample_next
from services.llm.engine.text_engine import TextEngine, chat_prompt

# Re-exported: callers of this engine name its types here.
__all__ = [
    "GenerationCancelled",
    "GenerationParams",
    "GenerationResult",
    "PromptTooLong",
    "Sample",
    "TextGenerator",
    "UnknownTokenId",
    "chat_prompt",
]


def has_windowed_layers(config: Any) -> bool:
    """Whether some attention layer of the model sees a sliding window only (Gemma 2 and 3,
    Mistral-style `sliding_window`): its cache keeps the window, not every position."""
    config = getattr(config, "text_config", config)
    layer_types = getattr(config, "layer_types", None)
    if layer_types:
        return any(kind != "full_attention" for kind in layer_types)
    return getattr(config, "sliding_window", None) is not None and bool(
        getattr(config, "use_sliding_window", True)
    )


class TextGenerator(TextEngine):
    """The transformers engine (`LLM_SERVER_ENGINE=transformers`), in float32 or bfloat16."""

    def __init__(
        self,
        model: Any,
        tokenizer: Any,
        *,
        max_batch_rows: int = 64,
        context_length: int = 8192,
        prefix_cache_entries: int = 16,
    ) -> None:
        eos = model.generation_config.eos_token_id
        eos_ids = set(eos if isinstance(eos, list) else [eos] if eos is not None else [])
        super().__init__(tokenizer, context_length=context_length, eos_ids=eos_ids)
        self.model = model.eval()
        self.max_batch_rows = max_batch_rows
        self.windowed = has_windowed_layers(model.config)
        self.prefix_cache = PrefixCache(0 if self.windowed else prefix_cache_entries)

    @classmethod
    def from_checkpoint(cls, path: Path, *, dtype: torch.dtype, **kwargs: Any) -> TextGenerator:
        from transformers import AutoModelForCausalLM, AutoTokenizer

        tokenizer = AutoTokenizer.from_pretrained(path)
        model = AutoModelForCausalLM.from_pretrained(path, dtype=dtype)
        return cls(model, tokenizer, **kwargs)

    def generate(
        self,
        prompts: Sequence[str | list[int]],
        params: GenerationParams,
        cancel: threading.Event | None = None,
    ) -> GenerationResult:
        encoded = self.check_prompts(prompts, params)
        slots = [Sample(p, j) for p in range(len(prompts)) for j in range(params.n)]
        rng = request_generator(params.seed)
        cancel = cancel or threading.Event()
        # A windowed cache cannot be padded: one prompt's rows at a time.
        groups = (
            [slots[p * params.n : (p + 1) * params.n] for p in range(len(prompts))]
            if self.windowed
            else [slots]
        )
        with self.lock, torch.inference_mode():
            for group in groups:
                for start in range(0, len(group), self.max_batch_rows):
                    self._decode_batch(
                        encoded, group[start : start + self.max_batch_rows], params, rng, cancel
                    )
        return GenerationResult(slots, prompt_tokens=sum(len(e) for e in encoded))

    def _prefill(self, encoded: list[list[int]], rows: list[Sample]) -> tuple[Any, ...]:
        unique = sorted({s.prompt_index for s in rows})
        width = max(len(encoded[p]) for p in unique)
        if self.prefix_cache.entries > 0 or len({len(encoded[p]) for p in unique}) > 1:
            return self._prefill_each(encoded, rows, unique, width)
        ids = torch.full((len(unique), width), self.pad_id, dtype=torch.long)
        mask = torch.zeros((len(unique), width), dtype=torch.long)
        for r, p in enumerate(unique):  # left padding keeps every row's last token aligned
            ids[r, width - len(encoded[p]) :] = torch.tensor(encoded[p])
            mask[r, width - len(encoded[p]) :] = 1
        positions = (mask.cumsum(-1) - 1).clamp(min=0)
        padded = bool((mask == 0).any())
        out = self.model(
            input_ids=ids,
            attention_mask=mask if padded else None,
            position_ids=positions,
            use_cache=True,
            logits_to_keep=1,
        )
        expand = torch.tensor([unique.index(s.prompt_index) for s in rows])
        cache = out.cache
        cache.batch_select_indices(expand)
        # Without padding no mask is needed at all, and the causal fast path runs each step.
        row_mask = mask[expand] if padded else None
        return cache, out.logits[:, -1][expand], row_mask, positions[:, -1][expand]

    def _prefill_each(
        self, encoded: list[list[int]], rows: list[Sample], unique: list[int], width: int
    ) -> tuple[Any, ...]:
        caches, last_logits = [], []
        for p in unique:
            cache, logits = self._prefill_one(encoded[p])
            caches.append(cache)
            last_logits.append(logits)
        cache = caches[0]
        for i, layer in enumerate(cache.layers):  # left-pad every row's keys and values
            for name in ("keys", "values"):
                parts = [getattr(c.layers[i], name) for c in caches]
                padded = [torch.nn.functional.pad(t, (0, 0, width - t.shape[-2], 0)) for t in parts]
                setattr(layer, name, torch.cat(padded, dim=0))
        lengths = torch.tensor([len(encoded[p]) for p in unique])
        mask = (torch.arange(width)[None, :] >= (width - lengths)[:, None]).long()
        expand = torch.tensor([unique.index(s.prompt_index) for s in rows])
        cache.batch_select_indices(expand)
        return cache, torch.cat(last_logits)[expand], mask[expand], (lengths - 1)[expand]

    def _prefill_one(self, ids: list[int]) -> tuple[Any, torch.Tensor]:
        reused, layers = self.prefix_cache.lookup(ids)
        if layers is None:
            out = self.model(input_ids=torch.tensor([ids]), use_cache=True, logits_to_keep=1)
        else:
            out = self.model(
                input_ids=torch.tensor([ids[reused:]]),
                position_ids=torch.arange(reused, len(ids))[None, :],
                cache=DynamicCache(ddp_cache_data=layers),
                use_cache=True,
                logits_to_keep=1,
            )
        self.prefix_cache.store(ids, out.cache)
        return out.cache, out.logits[:, -1]

    def _decode_batch(
        self,
        encoded: list[list[int]],
        rows: list[Sample],
        params: GenerationParams,
        rng: torch.Generator,
        cancel: threading.Event,
    ) -> None:
        if cancel.is_set():
            raise GenerationCancelled
        cache, logits, mask, last_pos = self._prefill(encoded, rows)
        active = list(rows)
        for step in range(params.max_tokens):
            if cancel.is_set():
                raise GenerationCancelled
            logprobs = torch.log_softmax(logits.float(), dim=-1)
            next_ids = sample_next(logprobs, params.temperature, params.top_p, rng)
            chosen = logprobs.gather(1, next_ids[:, None]).squeeze(1).tolist()
            top = None
            if params.top_logprobs:
                values, indices = logprobs.topk(params.top_logprobs, dim=-1)
                top = (values.tolist(), indices.tolist())
            keep: list[int] = []
            for r, (sample, token) in enumerate(zip(active, next_ids.tolist(), strict=True)):
                if token in self.eos_ids:
                    sample.finish_reason = "stop"
                    continue
                sample.token_ids.append(token)
                if params.top_logprobs is not None:
                    sample.token_logprobs.append(chosen[r])
                    sample.top_logprobs.append(
                        dict(zip(top[1][r], top[0][r], strict=True)) if top else {}
                    )
                if params.stop and self.hit_stop(sample, params.stop):
                    sample.finish_reason = "stop"
                    continue
                if step + 1 < params.max_tokens:
                    keep.append(r)
            if params.on_step is not None:
                params.on_step(rows)
            if not keep:
                break
            if len(keep) < len(active):
                index = torch.tensor(keep)
                cache.batch_select_indices(index)
                next_ids, last_pos = next_ids[index], last_pos[index]
                mask = mask[index] if mask is not None else None
                active = [active[r] for r in keep]
            if mask is not None:
                mask = torch.cat([mask, torch.ones((len(active), 1), dtype=mask.dtype)], dim=1)
            last_pos = last_pos + 1
            out = self.model(
                input_ids=next_ids[:, None],
                attention_mask=mask,
                position_ids=last_pos[:, None],
                cache=cache,
                use_cache=True,
            )
            logits = out.logits[:, -1]
        for sample in rows:
            if sample.text is None:
                sample.text = self.decode(sample.token_ids)
