"""Typed client of the simulator's REST API (`sim/`): tasks, sessions, states and scene
graphs. The action stream is a WebSocket (docs/sim-stream-protocol.md), not this client."""

from __future__ import annotations

from shared.clients.base import ServiceClient
from shared.models.sim import (
    ObservationPublic,
    OutcomePublic,
    SceneBoxes,
    SceneGraphPublic,
    SessionCreate,
    SessionPublic,
    TasksPublic,
)


class SimClient(ServiceClient):
    async def tasks(self) -> TasksPublic:
        return await self.call("GET", "/tasks", TasksPublic)

    async def create_session(self, request: SessionCreate) -> SessionPublic:
        return await self.call("POST", "/sessions", SessionPublic, body=request)

    async def session(self, session_id: str) -> SessionPublic:
        return await self.call("GET", f"/sessions/{session_id}", SessionPublic)

    async def delete_session(self, session_id: str) -> None:
        await self.request("DELETE", f"/sessions/{session_id}")

    async def state(self, session_id: str) -> ObservationPublic:
        return await self.call("GET", f"/sessions/{session_id}/state", ObservationPublic)

    async def outcome(self, session_id: str) -> OutcomePublic:
        return await self.call("GET", f"/sessions/{session_id}/outcome", OutcomePublic)

    async def scene_graph(
        self,
        session_id: str,
        *,
        boxes: SceneBoxes = "segmentation",
    ) -> SceneGraphPublic:
        return await self.call(
            "GET", f"/sessions/{session_id}/scene-graph", SceneGraphPublic, params={"boxes": boxes}
        )
