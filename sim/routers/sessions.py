"""Sessions: create, list, get, delete, reset, state, outcome, render, episode download."""

from __future__ import annotations

import json
from typing import Annotated, Literal

from fastapi import APIRouter, Query, Response

from shared import msgpack_numpy
from shared.forwarded import ForwardedPrefixDep
from shared.models.sim import (
    ConfigPublic,
    ObservationPublic,
    OutcomePublic,
    SceneGraphPublic,
    SessionCreate,
    SessionPublic,
    SessionReset,
    SessionsPublic,
)
from shared.problem import ProblemError
from sim.core.observation import observation_public, outcome_public
from sim.core.rendering import RenderingUnavailable, encode
from sim.core.scene_graph import build_scene_graph
from sim.core.tasks.base import ManipulationTask
from sim.dependencies import ManagerDep, RendererDep, SessionDep, SettingsDep
from sim.sessions import Session

router = APIRouter(prefix="/sessions", tags=["sessions"])


def session_public(session: Session, prefix: str = "") -> SessionPublic:
    config = session.state.config
    return SessionPublic(
        id=session.id,
        task=session.task.name,
        config=ConfigPublic(name=config.name, split=config.split, instruction=config.instruction),
        seed=session.state.seed,
        paced=session.paced,
        tick=session.state.tick,
        outcome=outcome_public(session.state),
        streaming=session.streaming,
        created_at=session.created_at,
        stream_path=f"{prefix}/sessions/{session.id}/stream",
    )


@router.post("", response_model=SessionPublic, status_code=201, summary="Start a session")
async def create(
    body: SessionCreate, manager: ManagerDep, prefix: ForwardedPrefixDep
) -> SessionPublic:
    return session_public(await manager.create(body), prefix)


@router.get("", response_model=SessionsPublic, summary="Sessions held by this simulator")
async def list_sessions(manager: ManagerDep, prefix: ForwardedPrefixDep) -> SessionsPublic:
    data = [session_public(s, prefix) for s in manager.sessions.values()]
    return SessionsPublic(data=data, count=len(data))


@router.get("/{session_id}", response_model=SessionPublic, summary="One session")
async def get(session: SessionDep, prefix: ForwardedPrefixDep) -> SessionPublic:
    return session_public(session, prefix)


@router.delete("/{session_id}", status_code=204, summary="End a session")
async def delete(session: SessionDep, manager: ManagerDep) -> Response:
    await manager.delete(session)
    return Response(status_code=204)


@router.post("/{session_id}/reset", response_model=SessionPublic, summary="New episode")
async def reset(
    body: SessionReset, session: SessionDep, manager: ManagerDep, prefix: ForwardedPrefixDep
) -> SessionPublic:
    return session_public(await manager.reset(session, body), prefix)


@router.get("/{session_id}/state", response_model=ObservationPublic, summary="Current state")
async def state(session: SessionDep) -> ObservationPublic:
    async with session.lock:
        return observation_public(session.task, session.state)


@router.get("/{session_id}/outcome", response_model=OutcomePublic, summary="Episode outcome")
async def outcome(session: SessionDep) -> OutcomePublic:
    return outcome_public(session.state)


@router.get(
    "/{session_id}/render",
    summary="Render a camera image",
    response_class=Response,
    responses={200: {"content": {"image/png": {}, "image/jpeg": {}}, "description": "The image"}},
)
async def render(
    session: SessionDep,
    renderer: RendererDep,
    settings: SettingsDep,
    camera: Annotated[Literal["scene", "wrist"], Query(description="Which camera.")] = "scene",
    width: Annotated[
        int, Query(ge=16, le=640, description="Pixels; at most the scene's framebuffer, 640.")
    ] = 320,
    height: Annotated[
        int, Query(ge=16, le=480, description="Pixels; at most the scene's framebuffer, 480.")
    ] = 240,
    format: Annotated[Literal["png", "jpeg"], Query(description="Encoding.")] = "png",
) -> Response:
    if width * height > settings.max_render_pixels:
        raise ProblemError.invalid_field(
            "query.width", f"width x height may be at most {settings.max_render_pixels}"
        )
    try:
        async with session.lock:
            image = await renderer.rgb(session.state, camera, width, height)
    except RenderingUnavailable as exc:
        raise ProblemError(503, str(exc)) from None
    return Response(encode(image, format), media_type=f"image/{format}")


@router.get(
    "/{session_id}/scene-graph",
    response_model=SceneGraphPublic,
    summary="2D scene graph of the third-person image",
)
async def scene_graph(
    session: SessionDep,
    renderer: RendererDep,
    width: Annotated[int, Query(ge=32, le=640, description="Image width (px).")] = 320,
    height: Annotated[int, Query(ge=32, le=480, description="Image height (px).")] = 240,
    boxes: Annotated[
        Literal["segmentation", "projection"],
        Query(description="Boxes from the segmentation render or the 3D state."),
    ] = "segmentation",
) -> SceneGraphPublic:
    task = session.task
    if not isinstance(task, ManipulationTask):
        # A scene graph names a gripper and the task's objects: a manipulation task's.
        raise ProblemError(409, f"{task.name} has no scene graph (no gripper, no objects)")
    async with session.lock:
        segmentation = None
        if boxes == "segmentation":
            try:
                segmentation = await renderer.segmentation(session.state, "scene", width, height)
            except RenderingUnavailable as exc:
                raise ProblemError(503, f"{exc}; ask for boxes=projection") from None
        graph = build_scene_graph(
            task, session.state, width=width, height=height, segmentation=segmentation
        )
        tick = session.state.tick
    return SceneGraphPublic.model_validate(
        {**graph.to_json(), "text": graph.to_text(), "tick": tick}
    )


@router.get(
    "/{session_id}/episode",
    summary="Download the recorded episode",
    response_class=Response,
    responses={
        200: {
            "content": {"application/msgpack": {}, "application/json": {}},
            "description": "Every executed tick",
        }
    },
)
async def episode(
    session: SessionDep,
    format: Annotated[Literal["msgpack", "json"], Query(description="Encoding.")] = "msgpack",
) -> Response:
    async with session.lock:
        record = session.recorder.export(session.state)
    if format == "msgpack":
        return Response(msgpack_numpy.packb(record), media_type="application/msgpack")
    jsonable = {k: v.tolist() if hasattr(v, "tolist") else v for k, v in record.items()}
    return Response(json.dumps(jsonable), media_type="application/json")
