"""`POST /v1/embeddings`: unit-norm sentence embeddings."""

from __future__ import annotations

import base64

import anyio
from fastapi import APIRouter

from services.llm.dependencies import RuntimeDep, SettingsDep
from services.llm.request_checks import check_model
from shared.domain_errors import InvalidInput
from shared.models.llm import Embedding, EmbeddingRequest, EmbeddingResponse, Usage

router = APIRouter(prefix="/v1", tags=["embeddings"])


@router.post("/embeddings", response_model=EmbeddingResponse, summary="Embed texts")
async def create(
    body: EmbeddingRequest, settings: SettingsDep, runtime: RuntimeDep
) -> EmbeddingResponse:
    model = check_model(body.model, settings.embedding_model_name)
    dimension = runtime.embedder.dimension
    if body.dimensions is not None and body.dimensions != dimension:
        # Refused, not ignored: a client asking for 256 must not silently get 384.
        raise InvalidInput(
            f"{model} embeds into {dimension} dimensions and cannot shorten them",
            field="body.dimensions",
        )
    texts = body.texts()
    vectors = await anyio.to_thread.run_sync(runtime.embedder.embed, texts)
    tokens = runtime.embedder.count_tokens(texts)
    data = [
        Embedding(
            index=i,
            embedding=(
                base64.b64encode(v.astype("<f4").tobytes()).decode()
                if body.encoding_format == "base64"
                else v.tolist()
            ),
        )
        for i, v in enumerate(vectors)
    ]
    return EmbeddingResponse(
        data=data, model=model, usage=Usage(prompt_tokens=tokens, total_tokens=tokens)
    )
