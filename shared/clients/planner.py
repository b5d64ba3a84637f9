"""Typed client of VINE's planner (System 2, `services/planner`)."""

from __future__ import annotations

from shared.clients.base import ServiceClient
from shared.models.planner import PlannersPublic, PlanPublic, PlanRequest


class PlannerClient(ServiceClient):
    async def planners(self) -> PlannersPublic:
        return await self.call("GET", "/planners", PlannersPublic)

    async def create_plan(self, request: PlanRequest) -> PlanPublic:
        return await self.call("POST", "/plans", PlanPublic, body=request)

    async def plan(self, plan_id: str) -> PlanPublic:
        return await self.call("GET", f"/plans/{plan_id}", PlanPublic)
