"""Robot profiles: the built-in ones and custom ones kept in Redis; calibration."""

from __future__ import annotations

import random
from typing import Annotated

import numpy as np
from fastapi import APIRouter, Path, Response

from services.clara.dependencies import ClaraDep, ProfilesDep, SettingsDep
from services.clara.engine.action_grammar import parse_plan
from services.clara.engine.pipeline import ClaraOptions
from services.clara.engine.uncertainty import context_sampling_sigma
from services.clara.llm_errors import llm_guard
from shared.models.clara import (
    CalibrateRequest,
    CalibrateResponse,
    RobotProfileCreate,
    RobotProfilePublic,
    RobotProfilesPublic,
)

router = APIRouter(prefix="/robots", tags=["robots"])
RobotName = Annotated[str, Path(min_length=1, max_length=40, description="Robot name.")]


@router.get("", response_model=RobotProfilesPublic, summary="List robot profiles")
async def list_robots(profiles: ProfilesDep) -> RobotProfilesPublic:
    data = await profiles.all()
    return RobotProfilesPublic(data=data, count=len(data))


@router.post(
    "", response_model=RobotProfilePublic, status_code=201, summary="Create a custom robot"
)
async def create(body: RobotProfileCreate, profiles: ProfilesDep) -> RobotProfilePublic:
    return await profiles.create(body)


@router.get("/{name}", response_model=RobotProfilePublic, summary="One robot profile")
async def get(name: RobotName, profiles: ProfilesDep) -> RobotProfilePublic:
    return await profiles.get(name)


@router.delete("/{name}", status_code=204, summary="Delete a custom robot")
async def delete(name: RobotName, profiles: ProfilesDep) -> Response:
    await profiles.delete(name)
    return Response(status_code=204)


@router.post(
    "/{name}/calibrate",
    response_model=CalibrateResponse,
    summary="Set the threshold from clear commands (section 3.8.1)",
)
async def calibrate(
    name: RobotName,
    body: CalibrateRequest,
    clara: ClaraDep,
    profiles: ProfilesDep,
    settings: SettingsDep,
) -> CalibrateResponse:
    profile = await profiles.get(name)
    options = ClaraOptions(samples=body.samples, max_plan_tokens=settings.max_plan_tokens)
    sigmas = []
    async with llm_guard():
        for i, example in enumerate(body.examples):
            _, texts = await clara.sample(
                profile, example.goal, example.scene, options, random.Random(i)
            )
            plans = [parse_plan(t) for t in texts]
            sigmas.append((await context_sampling_sigma(plans, clara.model.embed)).sigma)
    threshold = float(np.percentile(sigmas, body.percentile))
    await profiles.calibrate(name, threshold, body.percentile, len(sigmas))
    return CalibrateResponse(
        robot=name, threshold=threshold, percentile=body.percentile, sigmas=sigmas
    )
