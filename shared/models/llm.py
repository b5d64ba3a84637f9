"""The OpenAI-compatible LLM contract (`/v1/models`, `/v1/completions`,
`/v1/chat/completions`, `/v1/embeddings`): the subset of OpenAI's API that the platform uses,
so the same client talks to the embedded server, vLLM, llama.cpp server, Ollama or OpenAI."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from shared.models.common import MAX_WIRE_INT

Prompt = Annotated[str, Field(max_length=32_000)]
# A prompt as the model's token ids, as OpenAI's completions API also takes it.
TokenIds = Annotated[
    list[Annotated[int, Field(ge=0, le=MAX_WIRE_INT)]], Field(min_length=1, max_length=32_000)
]
StopList = Annotated[list[Annotated[str, Field(min_length=1, max_length=64)]], Field(max_length=4)]


class _Request(BaseModel):
    # OpenAI clients send fields we do not implement (e.g. `user`); accept and ignore them
    # rather than break a client that works against other servers. Types are strict: a
    # `"stream": 0` or a `"seed": true` is refused, not read as false or 1.
    model_config = ConfigDict(extra="ignore", strict=True)


class SamplingParams(_Request):
    model: str | None = Field(
        default=None, max_length=200, description="Model id; the served model when omitted."
    )
    n: int = Field(
        default=1,
        ge=1,
        le=128,
        description="Samples per prompt, generated in one batched pass. The embedded server "
        "takes at most LLM_SERVER_MAX_N (32 by default; 422 above) and prompts x n at most "
        "four times that.",
    )
    temperature: float = Field(default=1.0, ge=0.0, le=2.0, description="0 is greedy decoding.")
    top_p: float = Field(default=1.0, gt=0.0, le=1.0, description="Nucleus sampling mass.")
    max_tokens: int = Field(
        default=16,
        ge=1,
        le=8192,
        description="Tokens to generate at most; the embedded server takes at most "
        "LLM_SERVER_MAX_TOKENS_CAP (512 by default; 422 above).",
    )
    stop: str | StopList | None = Field(
        default=None, description="Up to 4 strings that end a sample."
    )
    seed: int | None = Field(
        default=None, ge=0, le=MAX_WIRE_INT, description="Makes sampling reproducible."
    )

    @field_validator("stop")
    @classmethod
    def _stop_list(cls, value: str | list[str] | None) -> list[str] | None:
        if isinstance(value, str):
            if not value or len(value) > 64:
                raise ValueError("a stop string must be 1 to 64 characters")
            return [value]
        return value

    def stop_list(self) -> list[str]:
        return list(self.stop or [])


class CompletionRequest(SamplingParams):
    prompt: (
        Prompt
        | Annotated[list[Prompt], Field(min_length=1, max_length=64)]
        | TokenIds
        | Annotated[list[TokenIds], Field(min_length=1, max_length=64)]
    ) = Field(
        description="One prompt or a list; each gets `n` samples. A prompt is text or the "
        "model's token ids (an id past the vocabulary is a 422)."
    )
    logprobs: int | None = Field(
        default=None,
        ge=0,
        le=5,
        description="Return the sampled tokens' logprobs and this "
        "many top alternatives per position.",
    )
    max_tokens: int = Field(
        default=16,
        ge=0,
        le=8192,
        description="Tokens to generate at most; the embedded server takes at most "
        "LLM_SERVER_MAX_TOKENS_CAP (512 by default; 422 above). 0 only with `echo`: nothing "
        "is generated and the prompt alone is returned (scored, with `logprobs`).",
    )
    echo: bool = Field(
        default=False,
        description="Return the prompt in front of the generated text; with `logprobs`, the "
        "logprobs cover the prompt's tokens first (the first token's is null). With "
        "`max_tokens: 0` this scores prompts: the legacy way to rank candidate continuations "
        "of a prefix. Not with `stream`.",
    )
    stream: bool = Field(
        default=False,
        description="Send the samples as server-sent events while they are generated "
        "(`data: {chunk}` lines, then `data: [DONE]`), as OpenAI's API does; not with logprobs "
        "or echo.",
    )

    def prompts(self) -> list[str | list[int]]:
        prompt: Any = self.prompt
        if isinstance(prompt, str) or isinstance(prompt[0], int):
            return [prompt]  # one prompt: text, or token ids
        return list(prompt)


class CompletionLogprobs(BaseModel):
    tokens: list[str] = Field(
        description="The tokens as text: the prompt's (with `echo`), then the generated ones."
    )
    token_logprobs: list[float | None] = Field(
        description="Log probability of each token; null for the prompt's first token (with "
        "`echo`), which has nothing before it."
    )
    top_logprobs: list[dict[str, float] | None] | None = Field(
        default=None,
        description="Most likely alternatives at each position; null for the prompt's first.",
    )
    text_offset: list[int] = Field(description="Character offset of each token in `text`.")


FinishReason = Literal["stop", "length"]


class CompletionChoice(BaseModel):
    index: int = Field(description="Position: prompt i, sample j has index i * n + j.")
    text: str = Field(
        description="The generated text (stop string excluded), after the prompt with `echo`."
    )
    logprobs: CompletionLogprobs | None = Field(default=None, description="When requested.")
    finish_reason: FinishReason = Field(description="`stop` (EOS or stop string) or `length`.")


class Usage(BaseModel):
    prompt_tokens: int = Field(description="Tokens in the prompt(s).")
    completion_tokens: int = Field(default=0, description="Tokens generated in all samples.")
    total_tokens: int = Field(description="Sum of both.")


class CompletionResponse(BaseModel):
    id: str = Field(description="Completion id.")
    object: Literal["text_completion"] = "text_completion"
    created: int = Field(description="Unix time.")
    model: str = Field(description="Model that answered.")
    choices: list[CompletionChoice] = Field(description="len(prompts) * n choices.")
    usage: Usage = Field(description="Token counts of the request.")


class ChatMessage(BaseModel):
    role: Literal["system", "user", "assistant"] = Field(description="Author of the message.")
    content: str = Field(max_length=32_000, description="Message text.")


class ChatCompletionRequest(SamplingParams):
    messages: list[ChatMessage] = Field(
        min_length=1, max_length=256, description="The conversation so far."
    )
    max_completion_tokens: int | None = Field(
        default=None, ge=1, le=8192, description="Alias of max_tokens (newer API)."
    )
    logprobs: bool = Field(default=False, description="Return logprobs of the sampled tokens.")
    top_logprobs: int | None = Field(
        default=None, ge=0, le=5, description="Alternatives per position (needs logprobs)."
    )
    stream: bool = Field(
        default=False,
        description="Send the reply as server-sent events of `chat.completion.chunk`s while "
        "it is generated, then `data: [DONE]`; not with logprobs.",
    )


class TopLogprob(BaseModel):
    token: str = Field(description="Token text.")
    logprob: float = Field(description="Its log probability.")


class TokenLogprob(TopLogprob):
    top_logprobs: list[TopLogprob] = Field(
        default_factory=list, description="Most likely alternatives."
    )


class ChoiceLogprobs(BaseModel):
    content: list[TokenLogprob] = Field(description="One entry per generated token.")


class ChatChoice(BaseModel):
    index: int = Field(description="Sample index.")
    message: ChatMessage = Field(description="The assistant's reply.")
    logprobs: ChoiceLogprobs | None = Field(default=None, description="When requested.")
    finish_reason: FinishReason = Field(description="`stop` or `length`.")


class ChatCompletionResponse(BaseModel):
    id: str = Field(description="Completion id.")
    object: Literal["chat.completion"] = "chat.completion"
    created: int = Field(description="Unix time.")
    model: str = Field(description="Model that answered.")
    choices: list[ChatChoice] = Field(description="`n` choices.")
    usage: Usage = Field(description="Token counts of the request.")


class EmbeddingRequest(_Request):
    model: str | None = Field(default=None, max_length=200, description="Embedding model id.")
    input: (
        Annotated[str, Field(max_length=8192)]
        | Annotated[
            list[Annotated[str, Field(max_length=8192)]], Field(min_length=1, max_length=512)
        ]
    ) = Field(description="Text or list of texts to embed.")
    encoding_format: Literal["float", "base64"] = Field(
        default="float", description="`base64` packs little-endian float32."
    )
    dimensions: int | None = Field(
        default=None,
        ge=1,
        le=65536,
        description="The model's own dimension, or absent: this model cannot shorten its "
        "embeddings, so any other value is refused (422).",
    )

    def texts(self) -> list[str]:
        return [self.input] if isinstance(self.input, str) else list(self.input)


class Embedding(BaseModel):
    object: Literal["embedding"] = "embedding"
    index: int = Field(description="Position of the input.")
    embedding: list[float] | str = Field(description="Unit-norm vector (or base64 float32).")


class EmbeddingResponse(BaseModel):
    object: Literal["list"] = "list"
    data: list[Embedding] = Field(description="One embedding per input.")
    model: str = Field(description="Model that answered.")
    usage: Usage = Field(description="Token counts of the request.")


class ModelCard(BaseModel):
    id: str = Field(description="Model id to pass as `model`.")
    object: Literal["model"] = "model"
    created: int = Field(description="Unix time the server loaded it.")
    owned_by: str = Field(description="Who publishes it.")
    kind: Literal["completion", "embedding"] = Field(description="Which endpoints serve it.")
    parent: str | None = Field(
        default=None, description="The base model a LoRA adapter is merged into; null for a base."
    )


class ModelList(BaseModel):
    object: Literal["list"] = "list"
    data: list[ModelCard] = Field(description="Served models.")
