"""The CTranslate2 engine (`LLM_SERVER_ENGINE=ctranslate2`): SmolLM2 with int8
weights on CTranslate2's CPU kernels, behind the same `TextEngine` as the transformers one.

On the 2-core development machine it prefills ~1.5x and decodes ~2x as fast as
transformers in bfloat16 (`bench/llm.py`, docs/benchmarks.md). A request's prompts are
decoded in runs of similar length (`ct2_batching.py`), each one `generate_batch` call whose
per-token callback does what the transformers loop does between steps: it records the
token, cuts the text at a stop string and ends the row there, ends every row once the
request is cancelled, and tells a stream what settled. Logprobs and their alternatives
come from the step's logits (`return_logits_vocab`), normalised here, so they are those of
the untempered distribution as in the transformers engine.

Greedy runs go to CTranslate2 at once and run side by side where it has several replicas
(`inter_threads`); sampled ones run one after another from one seeded random stream
(`ctranslate2.set_random_seed` under the engine's lock), so a `seed` reproduces a request.
A callback never raises into CTranslate2 (that aborts the process): an error is kept, the
row ended, and raised once the call returns.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from services.llm.engine.ct2_batching import Run, StepCost, plan_runs
from services.llm.engine.generation import (
    GenerationCancelled,
    GenerationParams,
    GenerationResult,
    Sample,
)
from services.llm.engine.text_engine import TextEngine, cut_at_stop

MIN_TOP_P = 1e-6


@dataclass
class _Row:
    sample: Sample
    steps: int = 0  # callbacks seen: generated tokens, an ending EOS included
    done: bool = False


@dataclass
class _Call:
    """What the callbacks of one request share. It holds no reference to the engine: a
    callback may be released on a CTranslate2 worker thread, and if that released the last
    reference to the generator, its destructor would join that very thread (and abort)."""

    params: GenerationParams
    slots: list[Sample]
    cancel: threading.Event
    eos_ids: set[int]
    decode: Callable[[list[int]], str]
    error: BaseException | None = None
    guard: threading.Lock = field(default_factory=threading.Lock)
    last_step: dict[int, int] = field(default_factory=dict)  # per run: the step seen last

    def on_token(self, step: Any, rows: list[_Row], index: int) -> bool:
        """CTranslate2's per-token callback; True ends the row."""
        try:
            with self.guard:
                if self.params.on_step is not None and step.step > self.last_step.get(index, -1):
                    self.last_step[index] = step.step
                    self.params.on_step(self.slots)  # the steps before this one settled
                return self._take(rows[step.batch_id], int(step.token_id))
        except BaseException as exc:  # raised by generate once CTranslate2 returns
            self.error = self.error or exc
            return True

    def _take(self, row: _Row, token: int) -> bool:
        row.steps += 1
        sample, params = row.sample, self.params
        if self.cancel.is_set() or self.error is not None:
            row.done = True
        elif token in self.eos_ids:
            sample.finish_reason, row.done = "stop", True
        else:
            sample.token_ids.append(token)
            if params.stop and cut_at_stop(sample, params.stop, self.decode):
                sample.finish_reason, row.done = "stop", True
        return row.done


def log_softmax(logits: np.ndarray) -> np.ndarray:
    shifted = logits.astype(np.float32) - logits.max(axis=-1, keepdims=True)
    return shifted - np.log(np.exp(shifted).sum(axis=-1, keepdims=True))


def top_alternatives(logprobs: np.ndarray, k: int) -> dict[int, float]:
    """The k most likely tokens of one distribution, most likely first."""
    if k <= 0:
        return {}
    part = np.argpartition(-logprobs, k - 1)[:k]
    part = part[np.argsort(-logprobs[part], kind="stable")]
    return {int(t): float(logprobs[t]) for t in part}


class Ct2Generator(TextEngine):
    def __init__(
        self,
        generator: Any,
        tokenizer: Any,
        *,
        eos_ids: set[int],
        max_batch_rows: int = 64,
        context_length: int = 8192,
        cost: StepCost = StepCost(),
    ) -> None:
        super().__init__(tokenizer, context_length=context_length, eos_ids=eos_ids)
        self.generator = generator
        self.folder: Path | None = None  # the converted model, when loaded from one
        self.max_batch_rows = max_batch_rows
        self.cost = cost
        self.vocabulary = tokenizer.convert_ids_to_tokens(list(range(len(tokenizer))))

    @classmethod
    def from_converted(
        cls,
        folder: Path,
        checkpoint: Path,
        *,
        compute_type: str,
        threads: int,
        replicas: int = 1,
        **kwargs: Any,
    ) -> Ct2Generator:
        """`folder`: a converted model (`ct2_conversion.py`); `checkpoint`: the transformers
        checkpoint it came from, whose tokenizer and end tokens it keeps; `threads` per
        replica, `replicas` decoding side by side."""
        import ctranslate2
        from transformers import AutoTokenizer, GenerationConfig

        tokenizer = AutoTokenizer.from_pretrained(checkpoint)
        eos = GenerationConfig.from_pretrained(checkpoint).eos_token_id
        eos_ids = set(eos if isinstance(eos, list) else [eos] if eos is not None else [])
        generator = ctranslate2.Generator(
            str(folder),
            device="cpu",
            compute_type=compute_type,
            intra_threads=threads,
            inter_threads=replicas,
        )
        engine = cls(generator, tokenizer, eos_ids=eos_ids, **kwargs)
        engine.folder = folder
        return engine

    @property
    def decode_ids(self) -> Callable[[list[int]], str]:
        """`decode` bound to the tokenizer alone (callbacks must not hold the engine)."""
        tokenizer = self.tokenizer

        def decode(ids: list[int]) -> str:
            return str(tokenizer.decode(ids, skip_special_tokens=False))

        return decode

    def tokens(self, ids: Sequence[int]) -> list[str]:
        return [self.vocabulary[t] for t in ids]

    def generate(
        self,
        prompts: Sequence[str | list[int]],
        params: GenerationParams,
        cancel: threading.Event | None = None,
    ) -> GenerationResult:
        import ctranslate2

        encoded = self.check_prompts(prompts, params)
        slots = [Sample(p, j) for p in range(len(prompts)) for j in range(params.n)]
        call = _Call(params, slots, cancel or threading.Event(), self.eos_ids, self.decode_ids)
        runs = plan_runs(encoded, params.n, params.max_tokens, self.max_batch_rows, self.cost)
        with self.lock:
            if call.cancel.is_set():
                raise GenerationCancelled
            seed = params.seed if params.seed is not None else int.from_bytes(os.urandom(4))
            ctranslate2.set_random_seed(seed % 2**32)
            pending = []
            for index, run in enumerate(runs):
                rows = [slots[p * params.n + j] for p in run.prompts for j in range(params.n)]
                for start in range(0, len(rows), self.max_batch_rows):
                    chunk = [_Row(s) for s in rows[start : start + self.max_batch_rows]]
                    pending.append(self._submit(encoded, run, chunk, call, index))
                    if params.temperature > 0:  # one seeded stream: one run at a time
                        self._finish(*pending[-1], call)
            if params.temperature == 0:
                for chunk, results in pending:
                    self._finish(chunk, results, call)
        if call.error is not None:
            raise call.error
        if call.cancel.is_set():
            raise GenerationCancelled
        return GenerationResult(slots, prompt_tokens=sum(len(e) for e in encoded))

    def _submit(
        self, encoded: list[list[int]], run: Run, rows: list[_Row], call: _Call, index: int
    ) -> tuple[list[_Row], list[Any]]:
        params = call.params
        sampled = params.temperature > 0
        static = self.tokens(encoded[run.prompts[0]][: run.static]) if run.static else None
        results = self.generator.generate_batch(
            [self.tokens(encoded[r.sample.prompt_index][run.static :]) for r in rows],
            asynchronous=not sampled,
            max_length=params.max_tokens,
            end_token=sorted(self.eos_ids),
            include_prompt_in_result=False,
            static_prompt=static,
            cache_static_prompt=False,  # its cache has no bound: it would grow per prompt
            sampling_topk=0 if sampled else 1,
            # CTranslate2 takes top_p as a float32 in (0, 1]: a smaller mass (the API allows
            # any > 0) would underflow to 0 and be refused; 1e-6 keeps the top token alone.
            sampling_topp=max(params.top_p, MIN_TOP_P) if sampled else 1.0,
            sampling_temperature=params.temperature if sampled else 1.0,
            return_logits_vocab=params.top_logprobs is not None,
            callback=lambda step: call.on_token(step, rows, index),
        )
        return rows, results

    def _finish(self, rows: list[_Row], results: list[Any], call: _Call) -> None:
        for row, result in zip(rows, results, strict=True):
            done = result.result() if hasattr(result, "result") else result
            sample = row.sample
            if call.params.top_logprobs is not None and row.steps:
                # The last `steps` entries are the generated tokens'; those before, the
                # prompt tokens CTranslate2 stepped through.
                steps = np.asarray(done.logits[0])[-row.steps :][: len(sample.token_ids)]
                logprobs = log_softmax(steps)
                for position, token in enumerate(sample.token_ids):
                    sample.token_logprobs.append(float(logprobs[position, token]))
                    sample.top_logprobs.append(
                        top_alternatives(logprobs[position], call.params.top_logprobs)
                    )
            if sample.text is None:
                sample.text = self.decode(sample.token_ids)
