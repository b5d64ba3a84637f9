"""`GET /planners`: the trained planners this process found (task x variant)."""

from __future__ import annotations

from fastapi import APIRouter

from services.planner.dependencies import RegistryDep
from shared.models.planner import PlannerPublic, PlannersPublic

router = APIRouter(prefix="/planners", tags=["planners"])


@router.get("", response_model=PlannersPublic, summary="List trained planners")
async def list_planners(registry: RegistryDep) -> PlannersPublic:
    data = [
        PlannerPublic(
            task=task,
            variant=variant,  # type: ignore[arg-type]
            backbone=str(manifest.get("backbone", {}).get("kind", "tiny")),
            parameters=manifest.get("metrics", {}).get("parameters"),
            metrics=manifest.get("metrics", {}),
        )
        for (task, variant), manifest in sorted(registry.manifests.items())
    ]
    return PlannersPublic(data=data, count=len(data))
