"""`GET /v1/models`: what this server serves."""

from fastapi import APIRouter

from services.llm.dependencies import RuntimeDep, SettingsDep
from shared.models.llm import ModelCard, ModelList

router = APIRouter(prefix="/v1", tags=["models"])


@router.get("/models", response_model=ModelList, summary="List served models")
async def list_models(settings: SettingsDep, runtime: RuntimeDep) -> ModelList:
    return ModelList(
        data=[
            ModelCard(
                id=settings.model_name,
                created=runtime.loaded_at,
                owned_by="HuggingFaceTB",
                kind="completion",
            ),
            ModelCard(
                id=settings.embedding_model_name,
                created=runtime.loaded_at,
                owned_by="sentence-transformers",
                kind="embedding",
            ),
        ]
    )
