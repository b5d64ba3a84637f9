"""`WS /sessions/{id}/stream`: the action stream (docs/sim-stream-protocol.md)."""

from __future__ import annotations

from fastapi import APIRouter, WebSocket

from shared.domain_errors import DomainError
from shared.problem import problem_from_domain, problem_response
from sim.stream import StreamConnection

router = APIRouter(tags=["stream"])


@router.websocket("/sessions/{session_id}/stream")
async def stream(websocket: WebSocket, session_id: str) -> None:
    app = websocket.app
    try:
        session = await app.state.sessions.get(session_id)
    except DomainError as exc:
        # Refuse the handshake with the same problem a REST call would get.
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
    connection = StreamConnection(
        websocket, session, app.state.sessions, app.state.settings, app.state.renderer
    )
    await connection.run()
