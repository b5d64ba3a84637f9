"""What a generation is asked for and what it returns, and the errors it raises: the domain
types every engine shares (`text_engine.py`), free of any model runtime."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field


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
    # a row's text so far is `TextEngine.settled_text(sample, params)`.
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


@dataclass
class PromptScore:
    token_ids: list[int]
    # Token i's logprob given tokens < i; None for the first, which has no context.
    token_logprobs: list[float | None]
    # The `top_logprobs` most likely tokens at each position ({} when none were asked).
    top_logprobs: list[dict[int, float] | None]
