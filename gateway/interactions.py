"""`POST /v1/interactions`: the verbal chain end to end, orchestrated at the front door.

1. a simulator session of the task (the scene the arm is in);
2. CLARA classifies the command against the scene's objects (its scene graph's names);
3. ambiguous -> CLARA's question (answer it through `/v1/clara/sessions/{id}/answer`);
   infeasible -> the explanation; nothing moves;
4. clear -> the planner plans from the session's scene graph, the controller executes the
   plan in the session with video recording, and the gateway waits (up to `wait_s`) for it
   to end. The reply carries the decision, the plan and its tree, the execution's outcome
   and the paths of the tree drawing and the video.

Each step's failure is reported with the service's problem detail; the record is kept in
Redis for `GET /v1/interactions/{id}`.
"""

from __future__ import annotations

import asyncio
import time
import uuid
from typing import Any

import httpx
from fastapi import APIRouter, Path, Request

from shared.models.interactions import InteractionCreate, InteractionPublic
from shared.problem import ProblemError

router = APIRouter(prefix="/v1/interactions", tags=["interactions"])
FINAL = {"completed", "success", "failure", "stalled", "aborted", "error"}


class StepFailed(Exception):
    def __init__(self, step: str, status: int, detail: str) -> None:
        super().__init__(f"{step}: {status} {detail}")
        self.step, self.status, self.detail = step, status, detail


async def _call(
    request: Request, service: str, method: str, path: str, **kwargs: Any
) -> dict[str, Any]:
    base = request.app.state.settings.upstreams.get(service)
    if base is None:
        raise StepFailed(service, 503, f"no upstream for {service}")
    try:
        response = await request.app.state.client.request(method, f"{base}{path}", **kwargs)
    except httpx.HTTPError as exc:
        raise StepFailed(service, 503, f"unreachable ({type(exc).__name__})") from None
    if response.status_code >= 400:
        try:
            detail = str(response.json().get("detail", response.text[:300]))
        except ValueError:
            detail = response.text[:300]
        raise StepFailed(service, response.status_code, detail)
    data: dict[str, Any] = response.json()
    return data


def _scene_names(scene_graph: dict[str, Any]) -> list[str]:
    names = [n["name"] for n in scene_graph["nodes"] if n["kind"] != "gripper"]
    return list(dict.fromkeys(names))


def _key(request: Request, interaction_id: str) -> str:
    return str(request.app.state.store.key("gateway", "interaction", interaction_id))


async def _admit(request: Request) -> None:
    _, refusal = await request.app.state.access.admit(request.headers.get("authorization"))
    if refusal is not None:
        raise ProblemError(refusal.status, refusal.detail, headers=refusal.headers)


@router.post("", response_model=InteractionPublic, summary="Command -> CLARA -> plan -> act")
async def create_interaction(body: InteractionCreate, request: Request) -> InteractionPublic:
    await _admit(request)
    timing: dict[str, float] = {}
    record: dict[str, Any] = {"id": uuid.uuid4().hex, "command": body.command, "decision": {}}

    def lap(name: str, started: float) -> None:
        timing[name] = round((time.perf_counter() - started) * 1000, 1)

    try:
        started = time.perf_counter()
        session = await _call(
            request,
            "sim",
            "POST",
            "/sessions",
            json={"task": body.task, "config": body.config, "seed": body.seed, "paced": False},
        )
        record["session_id"] = session["id"]
        graph = await _call(
            request,
            "sim",
            "GET",
            f"/sessions/{session['id']}/scene-graph",
            params={"boxes": "projection"},
        )
        lap("session", started)
        started = time.perf_counter()
        decision = await _call(
            request,
            "clara",
            "POST",
            "/classify",
            json={
                "goal": body.command,
                "robot": body.robot,
                "scene": {"objects": _scene_names(graph)},
                "samples": body.samples,
                "seed": body.seed,
            },
        )
        lap("clara", started)
        record["decision"] = {k: v for k, v in decision.items() if k != "samples"}
        if decision["label"] != "clear":
            record["status"] = (
                "needs_clarification" if decision["label"] == "ambiguous" else "refused"
            )
            return await _finish(request, record, timing)
        started = time.perf_counter()
        plan = await _call(
            request,
            "planner",
            "POST",
            "/plans",
            json={
                "instruction": body.command,
                "task": body.task,
                "variant": body.variant,
                "session_id": session["id"],
            },
        )
        lap("plan", started)
        record["plan"] = plan
        record["tree_svg_path"] = f"/v1/planner/plans/{plan['id']}/tree.svg"
        started = time.perf_counter()
        execution = await _call(
            request,
            "controller",
            "POST",
            "/executions",
            json={
                "session_id": session["id"],
                "task": body.task,
                "instruction": body.command,
                "plan_id": plan["id"],
                "options": {"record_video": True, "replan": body.replan},
            },
        )
        deadline = time.monotonic() + body.wait_s
        while execution["status"] not in FINAL and time.monotonic() < deadline:
            await asyncio.sleep(0.5)
            execution = await _call(request, "controller", "GET", f"/executions/{execution['id']}")
        lap("execution", started)
        record["execution"] = execution
        record["video_path"] = f"/v1/controller/executions/{execution['id']}/video.mp4"
        record["status"] = "executed" if execution["status"] in FINAL else "running"
    except StepFailed as failed:
        record["status"] = "failed"
        record["error"] = str(failed)
        record.setdefault("session_id", "")
    return await _finish(request, record, timing)


async def _finish(
    request: Request, record: dict[str, Any], timing: dict[str, float]
) -> InteractionPublic:
    public = InteractionPublic.model_validate({**record, "timing_ms": timing})
    await request.app.state.store.set_json(
        _key(request, public.id), public.model_dump(mode="json"), ttl_s=3600
    )
    return public


@router.get("/{interaction_id}", response_model=InteractionPublic, summary="One interaction")
async def get_interaction(
    interaction_id: str = Path(pattern=r"^[0-9a-f]{32}$"), *, request: Request
) -> InteractionPublic:
    await _admit(request)
    saved = await request.app.state.store.get_json(_key(request, interaction_id))
    if saved is None:
        raise ProblemError(404, f"no interaction {interaction_id!r}")
    return InteractionPublic.model_validate(saved)
