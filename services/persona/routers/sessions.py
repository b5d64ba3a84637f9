"""Persona sessions over REST and their pose stream over a WebSocket."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Request, Response, WebSocket

from services.persona.dependencies import SessionsDep
from services.persona.pose_stream import PoseStream
from shared.domain_errors import DomainError
from shared.forwarded import forwarded_prefix
from shared.models.persona_api import (
    PersonaSessionCreate,
    PersonaSessionPublic,
    PersonaSessionsPublic,
)
from shared.problem import problem_from_domain, problem_response

router = APIRouter(tags=["sessions"])
SessionId = Annotated[str, Path(max_length=64, description="Session id.")]


def _stream_path(request: Request, session_id: str) -> str:
    return f"{forwarded_prefix(request)}/sessions/{session_id}/stream"


@router.post(
    "/sessions",
    response_model=PersonaSessionPublic,
    status_code=201,
    summary="Start a persona session (optionally driving a simulated persona robot)",
)
async def create(
    body: PersonaSessionCreate, sessions: SessionsDep, request: Request
) -> PersonaSessionPublic:
    session = await sessions.create(body)
    return session.public(_stream_path(request, session.id))


@router.get("/sessions", response_model=PersonaSessionsPublic, summary="Live sessions")
async def list_sessions(sessions: SessionsDep, request: Request) -> PersonaSessionsPublic:
    data = [s.public(_stream_path(request, s.id)) for s in await sessions.all()]
    return PersonaSessionsPublic(data=data, count=len(data))


@router.get("/sessions/{session_id}", response_model=PersonaSessionPublic, summary="One session")
async def get(
    session_id: SessionId, sessions: SessionsDep, request: Request
) -> PersonaSessionPublic:
    session = await sessions.get(session_id)
    return session.public(_stream_path(request, session.id))


@router.delete("/sessions/{session_id}", status_code=204, summary="End a session")
async def delete(session_id: SessionId, sessions: SessionsDep) -> Response:
    await sessions.delete(session_id)
    return Response(status_code=204)


@router.websocket("/sessions/{session_id}/stream")
async def stream(websocket: WebSocket, session_id: str) -> None:
    app = websocket.app
    try:
        session = await app.state.sessions.get(session_id)
    except DomainError as exc:  # refuse the handshake with the problem REST would give
        problem = problem_from_domain(exc)
        await websocket.send_denial_response(
            problem_response(problem.status, problem.detail, instance=websocket.url.path)
        )
        return
    if websocket.query_params.get("encoding", "msgpack") not in ("msgpack", "json"):
        await websocket.send_denial_response(
            problem_response(422, "query.encoding: msgpack or json", instance=websocket.url.path)
        )
        return
    settings = app.state.settings
    await PoseStream(
        websocket, session, app.state.sessions, settings.max_frame_bytes, settings.max_people
    ).run()
