"""`GET /policies`: the trained policies; `WS /policies/{task}/{policy}/stream` and `WS /`
(the default policy): the openpi-compatible policy server (policy_server.py)."""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, WebSocket

from services.controller.dependencies import RegistryDep
from services.controller.policy_server import serve_policy
from shared.domain_errors import DomainError
from shared.models.controller import PoliciesPublic, PolicyPublic
from shared.problem import problem_from_domain, problem_response

router = APIRouter(tags=["policies"])


@router.get("/policies", response_model=PoliciesPublic, summary="List trained policies")
async def list_policies(registry: RegistryDep) -> PoliciesPublic:
    data = [
        PolicyPublic(
            task=task,
            policy=name,  # type: ignore[arg-type]
            horizon=int(manifest["policy"]["horizon"]),
            metrics=manifest.get("metrics", {}),
        )
        for (task, name), manifest in sorted(registry.manifests.items())
    ]
    return PoliciesPublic(data=data, count=len(data))


async def _serve(websocket: WebSocket, task: str, name: str) -> None:
    registry = websocket.app.state.registry
    try:
        policy = await asyncio.to_thread(registry.get, task, name)
    except DomainError as exc:
        problem = problem_from_domain(exc)
        await websocket.send_denial_response(
            problem_response(problem.status, problem.detail, instance=websocket.url.path)
        )
        return
    await serve_policy(websocket, policy, task, name)


@router.websocket("/policies/{task}/{policy}/stream")
async def policy_stream(websocket: WebSocket, task: str, policy: str) -> None:
    await _serve(websocket, task, policy)


@router.websocket("/")
async def default_policy_stream(websocket: WebSocket) -> None:
    """What `WebsocketClientPolicy(host, port)` connects to."""
    task, _, name = websocket.app.state.settings.default_policy.rpartition("-")
    await _serve(websocket, task, name)
