"""`POST /v1/interactions` (the verbal chain, gateway/interaction_chain.py) and
`GET /v1/interactions/{id}`. Both need an API key, as every `/v1` route does."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Path, Request, Security
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from gateway.dependencies import AccessDep, ServicesDep, StoreDep
from gateway.interaction_chain import interaction_key, run_interaction
from shared.models.common import Problem
from shared.models.interactions import InteractionCreate, InteractionPublic
from shared.problem import ProblemError

# Declares the scheme in the OpenAPI document; the check itself is the gateway's own
# (AccessControl: constant-time key comparison, per-key rate limit).
API_KEY = HTTPBearer(auto_error=False, description="An API key: `Authorization: Bearer <key>`.")


async def require_key(
    request: Request,
    access: AccessDep,
    _credentials: Annotated[HTTPAuthorizationCredentials | None, Security(API_KEY)],
) -> None:
    """Runs before the body is read: a caller without a key learns nothing of the schema."""
    _, refusal = await access.admit(request.headers.get("authorization"))
    if refusal is not None:
        raise ProblemError(refusal.status, refusal.detail, headers=refusal.headers)


router = APIRouter(
    prefix="/v1/interactions",
    tags=["interactions"],
    dependencies=[Depends(require_key)],
    responses={
        401: {"model": Problem, "description": "Missing or invalid API key."},
        429: {"model": Problem, "description": "This key's rate limit is spent (Retry-After)."},
    },
)


@router.post("", response_model=InteractionPublic, summary="Command -> CLARA -> plan -> act")
async def create_interaction(
    body: InteractionCreate,
    services: ServicesDep,
    store: StoreDep,
) -> InteractionPublic:
    return await run_interaction(body, services, store)


@router.get("/{interaction_id}", response_model=InteractionPublic, summary="One interaction")
async def get_interaction(
    store: StoreDep, interaction_id: str = Path(pattern=r"^[0-9a-f]{32}$")
) -> InteractionPublic:
    saved = await store.get_json(interaction_key(store, interaction_id))
    if saved is None:
        raise ProblemError(404, f"no interaction {interaction_id!r}")
    return InteractionPublic.model_validate(saved)
