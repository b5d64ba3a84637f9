"""Typed client of CLARA (`services/clara`): classification, the clarifying dialogue and
robot profiles."""

from __future__ import annotations

from shared.clients.base import ServiceClient
from shared.models.clara import (
    AnswerRequest,
    ClassifyRequest,
    ClassifyResponse,
    DialoguePublic,
    RobotProfileCreate,
    RobotProfilePublic,
    RobotProfilesPublic,
)


class ClaraClient(ServiceClient):
    async def classify(self, request: ClassifyRequest) -> ClassifyResponse:
        return await self.call("POST", "/classify", ClassifyResponse, body=request)

    async def dialogue(self, session_id: str) -> DialoguePublic:
        return await self.call("GET", f"/sessions/{session_id}", DialoguePublic)

    async def answer(self, session_id: str, request: AnswerRequest) -> DialoguePublic:
        return await self.call(
            "POST", f"/sessions/{session_id}/answer", DialoguePublic, body=request
        )

    async def robots(self) -> RobotProfilesPublic:
        return await self.call("GET", "/robots", RobotProfilesPublic)

    async def robot(self, name: str) -> RobotProfilePublic:
        return await self.call("GET", f"/robots/{name}", RobotProfilePublic)

    async def create_robot(self, profile: RobotProfileCreate) -> RobotProfilePublic:
        return await self.call("POST", "/robots", RobotProfilePublic, body=profile)
