"""`POST /v1/interactions` (the verbal chain, gateway/interaction_chain.py) and
`GET /v1/interactions/{id}`. Both need an API key, as every `/v1` route does."""

from __future__ import annotations

from fastapi import APIRouter, Path, Request

from gateway.access import AccessControl
from gateway.dependencies import AccessDep, ServicesDep, StoreDep
from gateway.interaction_chain import interaction_key, run_interaction
from shared.models.interactions import InteractionCreate, InteractionPublic
from shared.problem import ProblemError

router = APIRouter(prefix="/v1/interactions", tags=["interactions"])


async def _admit(access: AccessControl, request: Request) -> None:
    _, refusal = await access.admit(request.headers.get("authorization"))
    if refusal is not None:
        raise ProblemError(refusal.status, refusal.detail, headers=refusal.headers)


@router.post("", response_model=InteractionPublic, summary="Command -> CLARA -> plan -> act")
async def create_interaction(
    body: InteractionCreate,
    request: Request,
    access: AccessDep,
    services: ServicesDep,
    store: StoreDep,
) -> InteractionPublic:
    await _admit(access, request)
    return await run_interaction(body, services, store)


@router.get("/{interaction_id}", response_model=InteractionPublic, summary="One interaction")
async def get_interaction(
    request: Request,
    access: AccessDep,
    store: StoreDep,
    interaction_id: str = Path(pattern=r"^[0-9a-f]{32}$"),
) -> InteractionPublic:
    await _admit(access, request)
    saved = await store.get_json(interaction_key(store, interaction_id))
    if saved is None:
        raise ProblemError(404, f"no interaction {interaction_id!r}")
    return InteractionPublic.model_validate(saved)
