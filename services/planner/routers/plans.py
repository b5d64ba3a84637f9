"""`POST /plans`: plan an instruction by tree search (Algorithm 1); the plan and its tree
are kept for `GET /plans/{id}` and drawn at `GET /plans/{id}/tree.svg`."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Response

from services.planner.dependencies import PlanningDep, SettingsDep, SimDep, StoreDep
from services.planner.tree_render import render_tree_svg
from shared.clients.base import ServiceError, ServiceUnreachable
from shared.clients.sim import SimClient
from shared.models.planner import PlanPublic, PlanRequest
from shared.models.sim import SceneBoxes
from shared.problem import ProblemError
from shared.redis_store import RedisStore
from shared.scene_text import scene_entities

router = APIRouter(prefix="/plans", tags=["plans"])
PlanId = Annotated[str, Path(pattern=r"^[0-9a-f]{32}$", description="Plan id.")]


async def _scene_of_session(sim: SimClient, session_id: str, boxes: SceneBoxes) -> str:
    try:
        graph = await sim.scene_graph(session_id, boxes=boxes)
    except ServiceError as exc:
        if exc.status == 404:
            raise ProblemError(404, f"no simulator session {session_id!r}") from None
        raise ProblemError(
            502, f"the simulator refused the scene graph: {exc}", headers={"Retry-After": "5"}
        ) from None
    except ServiceUnreachable as exc:
        raise ProblemError(
            503,
            f"the simulator is {exc.state} ({exc.cause}); check PLANNER_SIM_URL",
            headers={"Retry-After": "5"},
        ) from None
    return graph.text


def _key(store: RedisStore, plan_id: str) -> str:
    return store.key("planner", "plan", plan_id)


@router.post("", response_model=PlanPublic, summary="Plan an instruction by tree search")
async def create_plan(
    body: PlanRequest,
    planning: PlanningDep,
    sim: SimDep,
    store: StoreDep,
    settings: SettingsDep,
) -> PlanPublic:
    planning.registry.require(body.task, body.variant)  # 404 before asking the simulator
    scene = body.scene_graph
    if scene is not None and not scene_entities(scene):
        raise ProblemError.invalid_field(
            "body.scene_graph",
            "not a scene graph: no node line of the form `<name> at (<u>, <v>)` "
            "(GET /v1/sim/sessions/{id}/scene-graph `text` is one)",
        )
    if scene is None:
        scene = await _scene_of_session(sim, str(body.session_id), settings.scene_graph_boxes)
    plan = await planning.plan(body, scene)
    await store.set_json(_key(store, plan.id), plan.model_dump(), ttl_s=settings.plan_ttl_s)
    return plan


async def _load(store: RedisStore, plan_id: str) -> PlanPublic:
    saved = await store.get_json(_key(store, plan_id))
    if saved is None:
        raise ProblemError(404, f"no plan {plan_id!r} (plans are kept for PLANNER_PLAN_TTL_S)")
    return PlanPublic.model_validate(saved)


@router.get("/{plan_id}", response_model=PlanPublic, summary="A plan and its search tree")
async def get_plan(plan_id: PlanId, store: StoreDep) -> PlanPublic:
    return await _load(store, plan_id)


@router.get(
    "/{plan_id}/tree.svg",
    summary="The search tree drawn as SVG",
    response_class=Response,
    responses={200: {"content": {"image/svg+xml": {}}, "description": "The drawing."}},
)
async def plan_tree(plan_id: PlanId, store: StoreDep) -> Response:
    return Response(render_tree_svg(await _load(store, plan_id)), media_type="image/svg+xml")
