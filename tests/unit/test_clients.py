"""The typed clients' error model: a refusal is a ServiceError carrying the service's problem
document; a service that does not answer is ServiceUnreachable, saying whether it timed out."""

from __future__ import annotations

import socket

import httpx
import pytest
from fastapi import APIRouter

from shared.clients.base import ServiceError, ServiceUnreachable
from shared.clients.sim import SimClient
from shared.domain_errors import NotFound
from shared.service_app import create_service_app
from shared.settings.base import ServiceSettings

router = APIRouter()


@router.get("/sessions/{session_id}/scene-graph")
async def scene_graph(session_id: str) -> None:
    raise NotFound(f"no simulator session {session_id!r}")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def test_a_refusal_carries_the_services_problem() -> None:
    app = create_service_app(
        name="t", title="t", description="t", settings=ServiceSettings(), routers=[router]
    )
    transport = httpx.ASGITransport(app=app)
    async with httpx.AsyncClient(transport=transport) as http:
        sim = SimClient("http://sim", client=http)
        with pytest.raises(ServiceError) as refused:
            await sim.scene_graph("abc", boxes="projection")
    assert refused.value.status == 404
    assert refused.value.problem is not None
    assert refused.value.problem.detail == "no simulator session 'abc'"


async def test_a_service_that_is_not_there_is_unreachable() -> None:
    async with SimClient(f"http://127.0.0.1:{_free_port()}", timeout_s=5) as sim:
        with pytest.raises(ServiceUnreachable) as unreachable:
            await sim.tasks()
    assert not unreachable.value.timed_out and unreachable.value.cause == "ConnectError"
    assert unreachable.value.state == "unreachable"
