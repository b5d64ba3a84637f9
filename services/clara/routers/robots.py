"""Robot profiles: the built-in ones and custom ones kept in Redis; calibration."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Response

from services.clara.dependencies import CalibrationJobsDep, ProfilesDep
from shared.models.clara import (
    CalibrateRequest,
    CalibrationJob,
    RobotProfileCreate,
    RobotProfilePublic,
    RobotProfilesPublic,
)
from shared.problem import ProblemError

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
    response_model=CalibrationJob,
    status_code=202,
    summary="Start calibrating the threshold from clear commands (section 3.8.1)",
)
async def calibrate(
    name: RobotName, body: CalibrateRequest, jobs: CalibrationJobsDep
) -> CalibrationJob:
    return await jobs.start(name, body)


@router.get(
    "/{name}/calibrate/{job_id}",
    response_model=CalibrationJob,
    summary="Progress and result of a calibration job",
)
async def calibration_job(
    name: RobotName, job_id: Annotated[str, Path(max_length=64)], jobs: CalibrationJobsDep
) -> CalibrationJob:
    job = await jobs.get(job_id)
    if job is None or job["robot"] != name:
        raise ProblemError(404, f"no calibration job {job_id!r} for robot {name!r}")
    return CalibrationJob.model_validate(job)
