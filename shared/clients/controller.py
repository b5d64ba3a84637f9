"""Typed client of VINE's controller (System 1, `services/controller`): executions of a
plan in a simulator session. Their event stream and the policy stream are WebSockets."""

from __future__ import annotations

from shared.clients.base import ServiceClient
from shared.models.controller import ExecutionCreate, ExecutionPublic, PoliciesPublic


class ControllerClient(ServiceClient):
    async def policies(self) -> PoliciesPublic:
        return await self.call("GET", "/policies", PoliciesPublic)

    async def create_execution(self, request: ExecutionCreate) -> ExecutionPublic:
        return await self.call("POST", "/executions", ExecutionPublic, body=request)

    async def execution(self, execution_id: str) -> ExecutionPublic:
        return await self.call("GET", f"/executions/{execution_id}", ExecutionPublic)

    async def stop(self, execution_id: str) -> ExecutionPublic:
        return await self.call("POST", f"/executions/{execution_id}/stop", ExecutionPublic)
