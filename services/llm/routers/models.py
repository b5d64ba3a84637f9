"""`GET /v1/models` and `GET /v1/models/{id}`: what this server serves."""

from typing import Annotated

from fastapi import APIRouter, Path

from services.llm.dependencies import RuntimeDep, SettingsDep
from services.llm.engine.runtime import LLMRuntime
from shared.domain_errors import NotFound
from shared.models.llm import ModelCard, ModelList
from shared.settings.llm import LLMServerSettings

router = APIRouter(prefix="/v1", tags=["models"])


class UnknownModel(NotFound):
    """No model of that id is served here."""


@router.get("/models", response_model=ModelList, summary="List served models")
async def list_models(settings: SettingsDep, runtime: RuntimeDep) -> ModelList:
    return _served(settings, runtime)


@router.get("/models/{model_id:path}", response_model=ModelCard, summary="One served model")
async def get_model(
    model_id: Annotated[str, Path(max_length=200, description="A model id of GET /v1/models.")],
    settings: SettingsDep,
    runtime: RuntimeDep,
) -> ModelCard:
    served = _served(settings, runtime).data
    for card in served:
        if card.id == model_id:
            return card
    known = ", ".join(card.id for card in served)
    raise UnknownModel(f"no model {model_id!r} is served here; served: {known}")


def _served(settings: LLMServerSettings, runtime: LLMRuntime) -> ModelList:
    completions = [
        ModelCard(
            id=model.name,
            created=runtime.loaded_at,
            owned_by="HuggingFaceTB" if model.adapter is None else "this platform",
            kind="completion",
            parent=None if model.adapter is None else settings.model_name,
        )
        for model in runtime.completions.values()
    ]
    embedding = ModelCard(
        id=settings.embedding_model_name,
        created=runtime.loaded_at,
        owned_by="sentence-transformers",
        kind="embedding",
    )
    return ModelList(data=[*completions, embedding])
