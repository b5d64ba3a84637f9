"""Executions as the service runs them: each is an asyncio task driving one simulator
session through the executor, with its events kept for the events WebSocket (replayed to a
late subscriber, then live) and its public record saved to Redis on every change, so a
finished execution can still be read after its task is gone.

One execution per simulator session at a time (409), at most `max_executions` running
(429). Stopping one sets the executor's abort flag: it holds the arm and ends `aborted`.
"""

from __future__ import annotations

import asyncio
import uuid
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any

from services.controller.engine.executor import (
    ExecutionOptions,
    ExecutionReport,
    Executor,
    PlanStep,
)
from services.controller.engine.replanning import TreeBranches
from services.controller.policy_registry import PolicyRegistry
from services.controller.sim_link import LinkError, SimStreamLink
from shared.models.controller import ExecutionCreate, ExecutionPublic
from shared.problem import ProblemError
from shared.redis_store import RedisStore

FINISHED = "finished"
MAX_VIDEO_FRAMES = 1200  # ~8 min of execution at one frame per 8 ticks


@dataclass
class Execution:
    id: str
    request: ExecutionCreate
    steps: list[PlanStep]
    created_at: datetime
    status: str = "running"
    reason: str = ""
    edges_done: list[str] = field(default_factory=list)
    current_edge: int | None = 0
    ticks: int = 0
    queries: int = 0
    replans: int = 0
    outcome: str = "running"
    query_ms_p50: float | None = None
    query_ms_p99: float | None = None
    finished_at: datetime | None = None
    events: list[dict[str, Any]] = field(default_factory=list)
    changed: asyncio.Condition = field(default_factory=asyncio.Condition)
    executor: Executor | None = None
    task: asyncio.Task[None] | None = None
    frames: list[tuple[int, bytes]] = field(default_factory=list)

    @property
    def finished(self) -> bool:
        return self.finished_at is not None

    def public(self, prefix: str = "") -> ExecutionPublic:
        return ExecutionPublic(
            id=self.id,
            status=self.status,  # type: ignore[arg-type]
            reason=self.reason,
            session_id=self.request.session_id,
            task=self.request.task,
            policy=self.request.policy,
            instruction=self.request.instruction,
            edges=[s.edge for s in self.steps],
            edges_done=self.edges_done,
            current_edge=self.current_edge,
            ticks=self.ticks,
            queries=self.queries,
            replans=self.replans,
            outcome=self.outcome,
            query_ms_p50=self.query_ms_p50,
            query_ms_p99=self.query_ms_p99,
            created_at=self.created_at,
            finished_at=self.finished_at,
            events_path=f"{prefix}/executions/{self.id}/events",
        )


class ExecutionManager:
    def __init__(
        self,
        registry: PolicyRegistry,
        store: RedisStore,
        sim_url: str,
        *,
        max_executions: int,
        ttl_s: float,
        link_timeout_s: float,
        max_events: int,
    ) -> None:
        self.registry = registry
        self.store = store
        self.sim_url = sim_url
        self.max_executions = max_executions
        self.ttl_s = ttl_s
        self.link_timeout_s = link_timeout_s
        self.max_events = max_events
        self.executions: dict[str, Execution] = {}

    def _key(self, execution_id: str) -> str:
        return self.store.key("controller", "execution", execution_id)

    def running(self) -> list[Execution]:
        return [e for e in self.executions.values() if not e.finished]

    async def start(
        self, request: ExecutionCreate, steps: list[PlanStep], tree: dict[str, Any] | None
    ) -> Execution:
        if len(self.running()) >= self.max_executions:
            raise ProblemError(
                429,
                f"{self.max_executions} executions are running; stop one or retry",
                headers={"Retry-After": "5"},
            )
        busy = next((e for e in self.running() if e.request.session_id == request.session_id), None)
        if busy is not None:
            raise ProblemError(
                409, f"session {request.session_id} is being driven by execution {busy.id}"
            )
        policy = await asyncio.to_thread(self.registry.get, request.task, request.policy)
        frames = MAX_VIDEO_FRAMES if request.options.record_video else 0
        link = SimStreamLink(self.sim_url, request.session_id, self.link_timeout_s, frames)
        try:
            await link.observe()  # 404/503 now, as problem+json, rather than inside the task
        except LinkError as exc:
            await link.close()
            raise ProblemError(404 if "gone" in str(exc) else 503, str(exc)) from None
        o = request.options
        options = ExecutionOptions(
            kappa_done=o.kappa_done,
            execute_steps=o.execute_steps,
            flow_steps=o.flow_steps,
            samples=o.samples,
            noise_scale=o.noise_scale,
            seed=o.seed,
            replan=o.replan,
            max_edge_ticks=o.max_edge_ticks,
            min_edge_ticks=o.min_edge_ticks,
            verify_done=o.verify_done,
        )
        execution = Execution(uuid.uuid4().hex, request, steps, datetime.now(UTC))
        replanner = None
        if o.replan and tree is not None:
            branches = TreeBranches(tree, [s.edge for s in steps])

            async def replanner(k: int, scene: str) -> list[PlanStep] | None:
                return branches.next_best(k)

        async def on_event(event: dict[str, Any]) -> None:
            await self._event(execution, event)

        execution.executor = Executor(policy, link, options, on_event, replanner)
        execution.frames = link.frames  # filled as the link receives them
        self.executions[execution.id] = execution
        await self._save(execution)
        execution.task = asyncio.create_task(self._drive(execution, link))
        return execution

    async def _drive(self, execution: Execution, link: SimStreamLink) -> None:
        assert execution.executor is not None
        try:
            report = await execution.executor.run(execution.request.instruction, execution.steps)
            self._apply(execution, report)
        except asyncio.CancelledError:
            execution.status, execution.reason = "aborted", "the controller shut down"
        finally:
            await link.close()
            execution.finished_at = datetime.now(UTC)
            execution.current_edge = None
            await self._save(execution)
            async with execution.changed:
                execution.changed.notify_all()

    def _apply(self, execution: Execution, report: ExecutionReport) -> None:
        execution.status, execution.reason = report.status, report.reason
        execution.edges_done = list(report.edges_done)
        execution.ticks, execution.queries = report.ticks, report.queries
        execution.replans, execution.outcome = report.replans, report.outcome

    async def _event(self, execution: Execution, event: dict[str, Any]) -> None:
        kind = event["type"]
        if kind == "edge_started":
            execution.current_edge = int(event["index"])
        elif kind == "edge_done":
            execution.edges_done.append(str(event["edge"]))
        elif kind == "chunk":
            execution.ticks = int(event["tick"])
            execution.queries += 1
        elif kind == "replanned":
            execution.replans += 1
            k = int(event["index"])
            edges = list(event["edges"])
            execution.steps = execution.steps[:k] + [PlanStep(e, "") for e in edges]
        elif kind == FINISHED:
            execution.query_ms_p50 = event.get("query_ms_p50")
            execution.query_ms_p99 = event.get("query_ms_p99")
        stamped = {**event, "execution_id": execution.id, "seq": len(execution.events)}
        execution.events.append(stamped)
        del execution.events[: -self.max_events]
        if kind != "chunk":  # chunk events are frequent; the record is saved at edges
            await self._save(execution)
        async with execution.changed:
            execution.changed.notify_all()

    async def _save(self, execution: Execution) -> None:
        await self.store.set_json(
            self._key(execution.id), execution.public().model_dump(mode="json"), ttl_s=self.ttl_s
        )

    async def public(self, execution_id: str) -> ExecutionPublic:
        execution = self.executions.get(execution_id)
        if execution is not None:
            return execution.public()
        saved = await self.store.get_json(self._key(execution_id))
        if saved is None:
            raise ProblemError(404, f"no execution {execution_id!r}")
        return ExecutionPublic.model_validate(saved)

    def live(self, execution_id: str) -> Execution | None:
        return self.executions.get(execution_id)

    async def stop(self, execution_id: str) -> ExecutionPublic:
        execution = self.executions.get(execution_id)
        if execution is None:
            return await self.public(execution_id)  # 404, or already finished elsewhere
        if not execution.finished and execution.executor is not None:
            execution.executor.abort()
            if execution.task is not None:
                try:
                    await asyncio.wait_for(asyncio.shield(execution.task), 10.0)
                except TimeoutError:
                    pass
        return execution.public()

    async def close(self) -> None:
        for execution in self.running():
            if execution.task is not None:
                execution.task.cancel()
        tasks = [e.task for e in self.executions.values() if e.task is not None]
        await asyncio.gather(*tasks, return_exceptions=True)
