"""Run a generation (or a scoring of prompts) off the event loop, stop it when the caller
disconnects, and turn a too-long prompt into a 422 naming it.

A client that gives up (a timeout, a closed connection) must not keep the model busy: with
one generation at a time, abandoned requests would otherwise queue up in front of live
ones. A watcher waits for the disconnect and sets the generation's cancel flag, which the decode
loop checks at every token and before taking the model lock's turn.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
from collections.abc import AsyncIterator, Callable, Sequence
from dataclasses import dataclass, replace
from typing import TypeVar

import anyio
from starlette.requests import Request

from services.llm.engine.generation import (
    GenerationCancelled,
    GenerationParams,
    GenerationResult,
    PromptScore,
    PromptTooLong,
    Sample,
    UnknownTokenId,
)
from services.llm.engine.runtime import CompletionModel
from shared.disconnect import wait_for_disconnect
from shared.problem import ProblemError

T = TypeVar("T")


async def _watch(request: Request, cancel: threading.Event) -> None:
    await wait_for_disconnect(request)
    cancel.set()


async def _off_loop(
    work: Callable[[threading.Event], T],
    prompts: Sequence[str | list[int]],
    field: str,
    request: Request,
) -> T:
    cancel = threading.Event()
    watcher = asyncio.create_task(_watch(request, cancel))
    try:
        return await anyio.to_thread.run_sync(work, cancel)
    except (PromptTooLong, UnknownTokenId) as exc:
        where = f"{field}.{exc.index}" if len(prompts) > 1 else field
        raise ProblemError.invalid_field(where, str(exc)) from None
    except GenerationCancelled:
        request.app.state.cancelled.inc()
        raise ProblemError(499, "the client closed the request; generation stopped") from None
    finally:
        cancel.set()  # also stops the watcher
        watcher.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await watcher


async def generate(
    model: CompletionModel,
    prompts: Sequence[str | list[int]],
    params: GenerationParams,
    field: str,
    request: Request,
) -> GenerationResult:
    def work(cancel: threading.Event) -> GenerationResult:
        return model.generator.generate(prompts, params, cancel)

    return await _off_loop(work, prompts, field, request)


async def score(
    model: CompletionModel, encoded: list[list[int]], top_logprobs: int, request: Request
) -> list[PromptScore]:
    """Every prompt token's logprob (`echo` with `logprobs`); the prompts checked already."""

    def work(cancel: threading.Event) -> list[PromptScore]:
        return model.scorer.score(encoded, top_logprobs, cancel)

    return await _off_loop(work, encoded, "body.prompt", request)


def unsampled(encoded: list[list[int]], n: int) -> GenerationResult:
    """`max_tokens: 0`: n empty samples per prompt, as if each had hit its length at once."""
    samples = [Sample(p, j, text="") for p in range(len(encoded)) for j in range(n)]
    return GenerationResult(samples, prompt_tokens=sum(len(ids) for ids in encoded))


@dataclass(frozen=True)
class TextDelta:
    """New text of one sample (its slot: prompt i, sample j), or its end with a reason."""

    prompt_index: int
    sample_index: int
    text: str
    finish_reason: str | None = None


def check_prompts(
    model: CompletionModel, prompts: Sequence[str | list[int]], params: GenerationParams, field: str
) -> list[list[int]]:
    """The prompts' token ids; one too long or of unknown ids as a 422 (before a stream's
    first byte, or before scoring)."""
    try:
        return model.generator.check_prompts(prompts, params)
    except (PromptTooLong, UnknownTokenId) as exc:
        where = f"{field}.{exc.index}" if len(prompts) > 1 else field
        raise ProblemError.invalid_field(where, str(exc)) from None


class StreamingGeneration:
    """A generation read as text deltas while it decodes (server-sent events' source).

    It runs on a worker thread from `start`; `deltas` yields what each decode step settled;
    `close` (called by the response when it ends, the client gone or not) sets the cancel
    flag the decode loop checks at every token, waits for the thread and counts a stopped
    generation. A caller that hangs up mid-stream so frees the model at once."""

    def __init__(
        self,
        model: CompletionModel,
        prompts: Sequence[str | list[int]],
        params: GenerationParams,
        request: Request,
    ) -> None:
        self.model, self.prompts, self.params, self.request = model, prompts, params, request
        self.cancel = threading.Event()
        self.stopped = threading.Event()  # ended by its cancel flag
        self.queue: asyncio.Queue[list[TextDelta] | BaseException | None] = asyncio.Queue()
        self.sent: dict[tuple[int, int], int] = {}
        self.worker: asyncio.Task[None] | None = None

    def _deltas(self, rows: list[Sample], final: bool) -> list[TextDelta]:
        out = []
        for sample in rows:
            key = (sample.prompt_index, sample.sample_index)
            if self.sent.get(key, 0) < 0:
                continue  # already finished
            finished = final or sample.finish_reason == "stop"
            text = self.model.generator.settled_text(sample, self.params, finished)
            new = text[self.sent.get(key, 0) :]
            if new:
                out.append(TextDelta(*key, new))
            self.sent[key] = len(text)
            if finished:
                reason = "stop" if sample.finish_reason == "stop" else "length"
                out.append(TextDelta(*key, "", reason))
                self.sent[key] = -1
        return out

    def start(self) -> None:
        loop = asyncio.get_running_loop()

        def put(item: list[TextDelta] | BaseException | None) -> None:
            loop.call_soon_threadsafe(self.queue.put_nowait, item)

        def run() -> None:
            params = replace(self.params, on_step=lambda rows: put(self._deltas(rows, False)))
            try:
                result = self.model.generator.generate(self.prompts, params, self.cancel)
                put(self._deltas(result.samples, True))
                put(None)
            except GenerationCancelled as exc:
                self.stopped.set()
                put(exc)
            except BaseException as exc:  # handed to the reader, raised there
                put(exc)

        self.worker = asyncio.create_task(anyio.to_thread.run_sync(run))

    async def deltas(self) -> AsyncIterator[TextDelta]:
        while (item := await self.queue.get()) is not None:
            if isinstance(item, GenerationCancelled):
                return
            if isinstance(item, BaseException):
                raise item
            for delta in item:
                yield delta

    async def close(self) -> None:
        self.cancel.set()
        if self.worker is not None:
            with contextlib.suppress(asyncio.CancelledError):
                await self.worker
        if self.stopped.is_set():
            self.request.app.state.cancelled.inc()
