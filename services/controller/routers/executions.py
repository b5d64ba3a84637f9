"""`POST /executions` runs a plan in a simulator session; `GET /executions/{id}` reads it;
`POST /executions/{id}/stop` aborts it with the arm held; `WS /executions/{id}/events`
streams its events (every past one first, then live; closed with 1000 when it ends)."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable
from typing import Annotated, TypeVar

from fastapi import APIRouter, Path, Response, WebSocket, WebSocketDisconnect

from services.controller.dependencies import ManagerDep, PlannerDep, RegistryDep, SimDep
from services.controller.engine.executor import PlanStep
from services.controller.engine.replanning import plan_steps
from services.controller.video import frames_to_mp4
from shared.clients.base import ServiceError, ServiceUnreachable
from shared.forwarded import ForwardedPrefixDep
from shared.models.controller import FLAT_POLICIES, ExecutionCreate, ExecutionPublic
from shared.problem import ProblemError, problem_response
from shared.scene_text import node_centers, read_subgoal

router = APIRouter(prefix="/executions", tags=["executions"])
ExecutionId = Annotated[str, Path(pattern=r"^[0-9a-f]{32}$", description="Execution id.")]


AnswerT = TypeVar("AnswerT")


def _seen_from(execution: ExecutionPublic, prefix: str) -> ExecutionPublic:
    """The execution with its events path as the caller reaches it (through the gateway
    or not): stored executions hold the service's own path."""
    return execution.model_copy(update={"events_path": prefix + execution.events_path})


async def _answer(what: str, call: Awaitable[AnswerT]) -> AnswerT:
    """Another service's answer, its refusals as this request's problems."""
    try:
        return await call
    except ServiceError as exc:
        if exc.status == 404:
            raise ProblemError(404, f"no {what}: {exc}") from None
        raise ProblemError(502, f"the {what} request failed: {exc}") from None
    except ServiceUnreachable as exc:
        raise ProblemError(
            503, f"the {what} service is {exc.state} ({exc.cause})", headers={"Retry-After": "5"}
        ) from None


def _check_objects(steps: list[PlanStep], scene: str, field: str) -> None:
    """Every argument of every edge must name something in the session's scene."""
    names = {n for n in node_centers(scene) if not n.endswith((" open", " closed"))}
    for i, step in enumerate(steps):
        for arg in read_subgoal(step.edge).args:
            if arg not in names:
                raise ProblemError.invalid_field(
                    f"{field}[{2 * i + 1}]",
                    f"edge {step.edge!r} names {arg!r}, which is not in the session's scene "
                    f"(known: {', '.join(sorted(names))})",
                )


@router.post("", response_model=ExecutionPublic, status_code=202, summary="Execute a plan")
async def create_execution(
    body: ExecutionCreate,
    manager: ManagerDep,
    registry: RegistryDep,
    planner: PlannerDep,
    sim: SimDep,
    prefix: ForwardedPrefixDep,
) -> ExecutionPublic:
    registry.require(body.task, body.policy)
    graph = await _answer(
        "simulator session", sim.scene_graph(str(body.session_id), boxes="projection")
    )
    scene = graph.text
    tree = None
    if body.policy in FLAT_POLICIES:
        steps = [PlanStep("", "")]
    elif body.plan_id is not None:
        plan = await _answer("plan", planner.plan(body.plan_id))
        steps, tree = plan_steps(plan.plan), plan.tree.model_dump(mode="json")
        _check_objects(steps, scene, "plan_id")
    else:
        assert body.plan is not None
        steps = plan_steps(body.plan)
        _check_objects(steps, scene, "body.plan")
    execution = await manager.start(body, steps, tree)
    return _seen_from(execution.public(), prefix)


@router.get("/{execution_id}", response_model=ExecutionPublic, summary="One execution")
async def get_execution(
    execution_id: ExecutionId, manager: ManagerDep, prefix: ForwardedPrefixDep
) -> ExecutionPublic:
    return _seen_from(await manager.public(execution_id), prefix)


@router.post(
    "/{execution_id}/stop", response_model=ExecutionPublic, summary="Abort, holding the arm"
)
async def stop_execution(
    execution_id: ExecutionId, manager: ManagerDep, prefix: ForwardedPrefixDep
) -> ExecutionPublic:
    return _seen_from(await manager.stop(execution_id), prefix)


@router.get(
    "/{execution_id}/video.mp4",
    summary="The execution's camera video",
    response_class=Response,
    responses={200: {"content": {"video/mp4": {}}, "description": "The frames, as mp4."}},
)
async def execution_video(execution_id: ExecutionId, manager: ManagerDep) -> Response:
    execution = manager.live(execution_id)
    if execution is None:
        await manager.public(execution_id)  # 404 when unknown
        raise ProblemError(410, "this execution's frames are no longer held by this process")
    steps = execution.request.options.execute_steps
    video = await asyncio.to_thread(frames_to_mp4, list(execution.frames), steps)
    return Response(video, media_type="video/mp4")


@router.websocket("/{execution_id}/events")
async def execution_events(websocket: WebSocket, execution_id: str) -> None:
    manager = websocket.app.state.executions
    execution = manager.live(execution_id)
    if execution is None:
        try:
            await manager.public(execution_id)
            detail = f"execution {execution_id} has finished; GET it for the outcome"
            status = 410
        except ProblemError as exc:
            detail, status = exc.detail, exc.status
        await websocket.send_denial_response(
            problem_response(status, detail, instance=websocket.url.path)
        )
        return
    await websocket.accept()
    sent = 0
    try:
        while True:
            async with execution.changed:
                if sent >= len(execution.events) and not execution.finished:
                    try:
                        await asyncio.wait_for(execution.changed.wait(), 15.0)
                    except TimeoutError:
                        pass
            backlog = execution.events[sent:]
            for event in backlog:
                await websocket.send_json(event)
            sent += len(backlog)
            if execution.finished and sent >= len(execution.events):
                await websocket.close(1000, f"execution {execution.status}")
                return
    except WebSocketDisconnect:
        return
