"""The engine interface of the LLM server: what the routers and the OpenAI mapping need of
a language model, whichever runtime computes it (`LLM_SERVER_ENGINE`: CTranslate2 in
`ct2_generator.py`, transformers in `generator.py`).

Both engines share the model's own tokenizer, so prompt checks, stop strings and the text
of a sample are the same code here; an engine adds `generate` (batched sampling) and a
`PromptScoring` for `echo` with `logprobs`. One generation or scoring runs at a time per
engine (`lock`), so concurrent requests never share a cache or a random stream.
"""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import Any, Protocol

from services.llm.engine.generation import (
    GenerationParams,
    GenerationResult,
    PromptScore,
    PromptTooLong,
    Sample,
    UnknownTokenId,
)


class TextEngine(ABC):
    def __init__(self, tokenizer: Any, *, context_length: int, eos_ids: set[int]) -> None:
        self.tokenizer = tokenizer
        self.context_length = context_length
        self.pad_id = tokenizer.pad_token_id if tokenizer.pad_token_id is not None else 0
        if tokenizer.eos_token_id is not None:
            eos_ids = {*eos_ids, tokenizer.eos_token_id}
        self.eos_ids = eos_ids
        self.lock = threading.Lock()  # one forward pass at a time: generation or scoring

    @abstractmethod
    def generate(
        self,
        prompts: Sequence[str | list[int]],
        params: GenerationParams,
        cancel: threading.Event | None = None,
    ) -> GenerationResult:
        """`params.n` samples of every prompt; GenerationCancelled once `cancel` is set."""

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

    def hit_stop(self, sample: Sample, stops: tuple[str, ...]) -> bool:
        return cut_at_stop(sample, stops, self.decode)


def cut_at_stop(sample: Sample, stops: tuple[str, ...], decode: Callable[[list[int]], str]) -> bool:
    """Whether the sample's text now holds a stop string; if so its text is cut there and
    the tokens that lie wholly past the cut are dropped (with their logprobs, when the
    engine has them yet), so logprobs match the returned text."""
    text = decode(sample.token_ids)
    tail_from = max(0, len(text) - max(len(s) for s in stops) - 8)
    cut = min((pos for s in stops if (pos := text.find(s, tail_from)) >= 0), default=-1)
    if cut < 0:
        return False
    sample.text = text[:cut]
    while sample.token_ids and len(decode(sample.token_ids[:-1])) >= cut:
        sample.token_ids.pop()
        if sample.token_logprobs:
            sample.token_logprobs.pop()
            sample.top_logprobs.pop()
    return True


class PromptScoring(Protocol):
    """Every token's logprob in each prompt (OpenAI's `echo` with `logprobs`)."""

    def score(
        self,
        encoded: Sequence[list[int]],
        top_logprobs: int = 0,
        cancel: threading.Event | None = None,
    ) -> list[PromptScore]: ...


class NoChatTemplate(ValueError):
    """The model's tokenizer has no chat template (a pretrained model such as Gemma 3 270M):
    it completes text but cannot be given a conversation."""


def chat_prompt(tokenizer: Any, messages: list[dict[str, str]]) -> str:
    """The model's own chat template, ending where the assistant's reply begins."""
    if not getattr(tokenizer, "chat_template", None):
        raise NoChatTemplate("this model has no chat template: send it /v1/completions instead")
    return str(tokenizer.apply_chat_template(messages, tokenize=False, add_generation_prompt=True))
