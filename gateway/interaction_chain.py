"""The verbal chain end to end, orchestrated at the front door (`POST /v1/interactions`):

1. a simulator session of the task (the scene the arm is in);
2. CLARA classifies the command against the scene's objects (its scene graph's names), for
   the robot profile of the request or else the built-in one named after the task, whose
   actions are the skills the planner and controller have there;
3. ambiguous -> CLARA's question (answer it through `/v1/clara/sessions/{id}/answer`);
   infeasible -> the explanation; nothing moves;
4. clear -> the planner plans from the session's scene graph, the controller executes the
   plan in the session with video recording, and the chain waits (up to `wait_s`) for it
   to end. The record carries the decision, the plan and its tree, the execution's outcome
   and the paths of the tree drawing and the video.

Each step's failure is recorded with the service's problem detail. The services are
reached only through their typed clients; no HTTP framework in here.
"""

from __future__ import annotations

import asyncio
import time
import uuid
from collections.abc import Awaitable
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from gateway.dependencies import ServiceClients
from shared.clients.base import ServiceError, ServiceUnreachable
from shared.clients.sim import SimClient
from shared.domain_errors import InvalidInput
from shared.models.clara import ClassifyRequest
from shared.models.controller import FINAL_EXECUTION_STATUSES, ExecutionCreate
from shared.models.interactions import InteractionCreate, InteractionPublic
from shared.models.planner import PlanRequest
from shared.models.sim import SceneGraphPublic, SessionCreate, SessionPublic
from shared.redis_store import RedisStore

INTERACTION_TTL_S = 3600
POLL_S = 0.5
AnswerT = TypeVar("AnswerT")
RequestT = TypeVar("RequestT", bound=BaseModel)


class StepFailed(Exception):
    def __init__(self, step: str, status: int, detail: str) -> None:
        super().__init__(f"{step}: {status} {detail}")
        self.step, self.status, self.detail = step, status, detail


ClientT = TypeVar("ClientT")


def _needed(client: ClientT | None, service: str) -> ClientT:
    if client is None:
        raise StepFailed(service, 503, f"no upstream for {service}")
    return client


async def _step(service: str, call: Awaitable[AnswerT]) -> AnswerT:
    try:
        return await call
    except ServiceUnreachable as exc:
        raise StepFailed(service, 503, f"{exc.state} ({exc.cause})") from None
    except ServiceError as exc:
        detail = exc.problem.detail if exc.problem else str(exc).partition(": ")[2]
        raise StepFailed(service, exc.status, detail) from None


def _request(service: str, model: type[RequestT], fields: dict[str, Any]) -> RequestT:
    """The step's request, validated here by the contract the service holds: what it would
    refuse with a 422 is recorded as that step's failure, as the service would word it."""
    try:
        return model.model_validate(fields)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(part) for part in first["loc"])
        raise StepFailed(service, 422, f"body.{where}: {first['msg']}") from None


async def _session(sim: SimClient, request: SessionCreate) -> SessionPublic:
    """The episode's simulator session. A task or config the simulator does not know is the
    caller's input at fault: a 422 naming its field (the interaction's fields are named as
    the simulator's), not a failed interaction."""
    try:
        return await sim.create_session(request)
    except ServiceError as exc:
        errors = exc.problem.errors if exc.problem else []
        if exc.status == 422 and errors and errors[0].field in ("body.task", "body.config"):
            raise InvalidInput(errors[0].message, field=errors[0].field) from None
        raise


def _scene_names(graph: SceneGraphPublic) -> list[str]:
    names = [n.name for n in graph.nodes if n.kind != "gripper"]
    return list(dict.fromkeys(names))


def interaction_key(store: RedisStore, interaction_id: str) -> str:
    return str(store.key("gateway", "interaction", interaction_id))


async def run_interaction(
    body: InteractionCreate, services: ServiceClients, store: RedisStore
) -> InteractionPublic:
    timing: dict[str, float] = {}
    record: dict[str, Any] = {"id": uuid.uuid4().hex, "command": body.command, "decision": {}}

    def lap(name: str, started: float) -> None:
        timing[name] = round((time.perf_counter() - started) * 1000, 1)

    try:
        started = time.perf_counter()
        sim = _needed(services.sim, "sim")
        session = await _step(
            "sim",
            _session(
                sim,
                _request(
                    "sim",
                    SessionCreate,
                    {"task": body.task, "config": body.config, "seed": body.seed, "paced": False},
                ),
            ),
        )
        record["session_id"] = session.id
        graph = await _step("sim", sim.scene_graph(session.id, boxes="projection"))
        lap("session", started)
        started = time.perf_counter()
        request = _request(
            "clara",
            ClassifyRequest,
            {
                "goal": body.command,
                "robot": body.robot or body.task,
                "scene": {"objects": _scene_names(graph)},
                "samples": body.samples,
                "seed": body.seed,
            },
        )
        decision = await _step("clara", _needed(services.clara, "clara").classify(request))
        lap("clara", started)
        record["decision"] = decision.model_dump(mode="json", exclude={"samples"})
        if decision.label != "clear":
            record["status"] = "needs_clarification" if decision.label == "ambiguous" else "refused"
            return await _finish(store, record, timing)
        started = time.perf_counter()
        plan_request = _request(
            "planner",
            PlanRequest,
            {
                "instruction": body.command,
                "task": body.task,
                "variant": body.variant,
                "session_id": session.id,
            },
        )
        planner = _needed(services.planner, "planner")
        plan = await _step("planner", planner.create_plan(plan_request))
        lap("plan", started)
        record["plan"] = plan.model_dump(mode="json")
        record["tree_svg_path"] = f"/v1/planner/plans/{plan.id}/tree.svg"
        started = time.perf_counter()
        execution_request = _request(
            "controller",
            ExecutionCreate,
            {
                "session_id": session.id,
                "task": body.task,
                "instruction": body.command,
                "plan_id": plan.id,
                "options": {"record_video": True, "replan": body.replan},
            },
        )
        controller = _needed(services.controller, "controller")
        execution = await _step("controller", controller.create_execution(execution_request))
        deadline = time.monotonic() + body.wait_s
        while execution.status not in FINAL_EXECUTION_STATUSES and time.monotonic() < deadline:
            await asyncio.sleep(POLL_S)
            execution = await _step("controller", controller.execution(execution.id))
        lap("execution", started)
        record["execution"] = execution.model_dump(mode="json")
        record["video_path"] = f"/v1/controller/executions/{execution.id}/video.mp4"
        final = execution.status in FINAL_EXECUTION_STATUSES
        record["status"] = "executed" if final else "running"
    except StepFailed as failed:
        record["status"] = "failed"
        record["error"] = str(failed)
        record.setdefault("session_id", "")
    return await _finish(store, record, timing)


async def _finish(
    store: RedisStore, record: dict[str, Any], timing: dict[str, float]
) -> InteractionPublic:
    public = InteractionPublic.model_validate({**record, "timing_ms": timing})
    await store.set_json(
        interaction_key(store, public.id), public.model_dump(mode="json"), ttl_s=INTERACTION_TTL_S
    )
    return public
