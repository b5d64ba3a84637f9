"""OpenAI-compatible LLM client. Every service reaches an LLM only through this, with
`LLM_BASE_URL` (e.g. `http://127.0.0.1:8101/v1`, a vLLM or Ollama `/v1`, or the gateway's
`/v1/llm/v1`), so swapping the model server needs no code change."""

from __future__ import annotations

import os

import httpx

from shared.clients.base import ServiceClient
from shared.models.llm import (
    ChatCompletionRequest,
    ChatCompletionResponse,
    CompletionRequest,
    CompletionResponse,
    EmbeddingRequest,
    EmbeddingResponse,
    ModelList,
)
from shared.registry import SERVICES


def default_llm_base_url() -> str:
    return os.environ.get("LLM_BASE_URL", f"{SERVICES['llm'].resolved_url()}/v1").rstrip("/")


class LLMClient(ServiceClient):
    def __init__(
        self,
        base_url: str | None = None,
        *,
        api_key: str | None = None,
        timeout_s: float = 120.0,
        client: httpx.AsyncClient | None = None,
    ) -> None:
        super().__init__(
            base_url or default_llm_base_url(),
            api_key=api_key or os.environ.get("LLM_API_KEY"),
            timeout_s=timeout_s,
            client=client,
        )

    async def models(self) -> ModelList:
        return await self.call("GET", "/models", ModelList)

    async def complete(self, request: CompletionRequest) -> CompletionResponse:
        return await self.call("POST", "/completions", CompletionResponse, body=request)

    async def chat(self, request: ChatCompletionRequest) -> ChatCompletionResponse:
        return await self.call("POST", "/chat/completions", ChatCompletionResponse, body=request)

    async def embed(self, request: EmbeddingRequest) -> EmbeddingResponse:
        return await self.call("POST", "/embeddings", EmbeddingResponse, body=request)
