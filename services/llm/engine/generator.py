"""Batched text generation with a shared prefill.

All samples of a request are decoded in one batch (the `n` samples of CLARA's context
sampling cost about one forward per token, not n). Identical prompts are prefilled once and
their KV cache rows repeated. Different prompts are prefilled one by one and their caches
left-padded into one decode batch: prefill is compute-bound on a CPU, and padding every
prompt to the longest (CLARA's context samples differ by up to 2x in length) wasted a third
of it; a batch whose prompts are equally long is prefilled in one forward. Rows
that finish (EOS, stop string, length) leave the batch so the rest decode at full speed.
One generation runs at a time (a lock), so concurrent requests never share a cache or RNG.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from transformers import DynamicCache

from services.llm.engine.prefix_cache import PrefixCache
from services.llm.engine.sampling import request_generator, sample_next


class GenerationCancelled(RuntimeError):
    """The caller went away; the batch stopped so queued requests are not kept waiting."""


class UnknownTokenId(ValueError):
    """A prompt given as token ids holds one the model's vocabulary does not."""

    def __init__(self, index: int, token: int, vocabulary: int) -> None:
        super().__init__(f"token id {token} is not in the vocabulary (0..{vocabulary - 1})")
        self.index = index


class PromptTooLong(ValueError):
    def __init__(self, index: int, tokens: int, limit: int) -> None:
        super().__init__(
            f"prompt {index} has {tokens} tokens; with max_tokens the limit is {limit}"
        )
        self.index = index


@dataclass(frozen=True)
class GenerationParams:
    n: int = 1
    temperature: float = 1.0
    top_p: float = 1.0
    max_tokens: int = 16
    stop: tuple[str, ...] = ()
    top_logprobs: int | None = None  # None: no logprobs at all
    seed: int | None = None
    # Called on the decoding thread after every step with the batch's rows (streaming):
    # a row's text so far is `TextGenerator.settled_text(sample, params)`.
    on_step: Callable[[list[Sample]], None] | None = None


@dataclass
class Sample:
    prompt_index: int
    sample_index: int
    token_ids: list[int] = field(default_factory=list)
    token_logprobs: list[float] = field(default_factory=list)
    top_logprobs: list[dict[int, float]] = field(default_factory=list)
    text: str | None = None  # set when a stop string cut it; else decoded at the end
    finish_reason: str = "length"


@dataclass
class GenerationResult:
    samples: list[Sample]
    prompt_tokens: int

    @property
    def completion_tokens(self) -> int:
        return sum(len(s.token_ids) for s in self.samples)


class TextGenerator:
    def __init__(
        self,
        model: Any,
        tokenizer: Any,
        *,
        max_batch_rows: int = 64,
        context_length: int = 8192,
        prefix_cache_entries: int = 16,
    ) -> None:
        self.model = model.eval()
        self.tokenizer = tokenizer
        self.max_batch_rows = max_batch_rows
        self.context_length = context_length
        self.pad_id = tokenizer.pad_token_id if tokenizer.pad_token_id is not None else 0
        eos = model.generation_config.eos_token_id
        eos_ids = set(eos if isinstance(eos, list) else [eos] if eos is not None else [])
        if tokenizer.eos_token_id is not None:
            eos_ids.add(tokenizer.eos_token_id)
        self.eos_ids = eos_ids
        self.lock = threading.Lock()  # one forward pass at a time: generation or scoring
        self.prefix_cache = PrefixCache(prefix_cache_entries)

    @classmethod
    def from_checkpoint(cls, path: Path, *, dtype: torch.dtype, **kwargs: Any) -> TextGenerator:
        from transformers import AutoModelForCausalLM, AutoTokenizer

        tokenizer = AutoTokenizer.from_pretrained(path)
        model = AutoModelForCausalLM.from_pretrained(path, dtype=dtype)
        return cls(model, tokenizer, **kwargs)

    def encode(self, text: str) -> list[int]:
        return list(self.tokenizer(text)["input_ids"])

    def decode(self, ids: list[int]) -> str:
        return str(self.tokenizer.decode(ids, skip_special_tokens=False))

    def check_prompts(
        self, prompts: Sequence[str | list[int]], params: GenerationParams
    ) -> list[list[int]]:
        """The prompts' token ids (a prompt may come as ids already); PromptTooLong for one
        that leaves no room to generate, UnknownTokenId for an id past the vocabulary."""
        vocabulary = len(self.tokenizer)
        encoded = []
        for i, prompt in enumerate(prompts):
            if isinstance(prompt, str):
                encoded.append(self.encode(prompt))
                continue
            if unknown := [t for t in prompt if not 0 <= t < vocabulary]:
                raise UnknownTokenId(i, unknown[0], vocabulary)
            encoded.append(list(prompt))
        limit = self.context_length - params.max_tokens
        for i, ids in enumerate(encoded):
            if len(ids) > limit or not ids:
                raise PromptTooLong(i, len(ids), limit)
        return encoded

    def settled_text(self, sample: Sample, params: GenerationParams, finished: bool) -> str:
        """The text of a sample that no later token can take back: while it runs, a tail as
        long as the longest stop string is held back (it may yet turn out to begin one)."""
        if sample.text is not None:
            return sample.text
        text = self.decode(sample.token_ids)
        if finished or not params.stop:
            return text
        hold = max(len(s) for s in params.stop)
        return text[: max(0, len(text) - hold)]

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
        with self.lock, torch.inference_mode():
            for start in range(0, len(slots), self.max_batch_rows):
                self._decode_batch(
                    encoded, slots[start : start + self.max_batch_rows], params, rng, cancel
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
        longest_stop = max((len(s) for s in params.stop), default=0)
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
                if params.stop and self._hit_stop(sample, params.stop, longest_stop):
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

    def _hit_stop(self, sample: Sample, stops: tuple[str, ...], longest: int) -> bool:
        text = self.decode(sample.token_ids)
        tail_from = max(0, len(text) - longest - 8)
        cut = min((pos for s in stops if (pos := text.find(s, tail_from)) >= 0), default=-1)
        if cut < 0:
            return False
        sample.text = text[:cut]
        # Drop tokens that lie wholly past the cut so logprobs match the returned text.
        while sample.token_ids and len(self.decode(sample.token_ids[:-1])) >= cut:
            sample.token_ids.pop()
            if sample.token_logprobs:
                sample.token_logprobs.pop()
                sample.top_logprobs.pop()
        return True


def chat_prompt(tokenizer: Any, messages: list[dict[str, str]]) -> str:
    """The model's own chat template, ending where the assistant's reply begins."""
    return str(tokenizer.apply_chat_template(messages, tokenize=False, add_generation_prompt=True))
