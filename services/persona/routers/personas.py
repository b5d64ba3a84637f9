"""Personas (built-in and custom), their infusion jobs and behaviour databases."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query, Response

from services.persona.dependencies import (
    DatabasesDep,
    InfusionJobsDep,
    PersonasDep,
    SettingsDep,
)
from services.persona.stores import public
from shared.models.persona import all_observations
from shared.models.persona_api import (
    PERSONA_NAME_PATTERN,
    BehaviourDatabasePublic,
    InfusionJob,
    InfusionRequest,
    ObservationsPublic,
    PersonaCreate,
    PersonaPublic,
    PersonasPublic,
)

router = APIRouter(tags=["personas"])
PersonaName = Annotated[
    str, Path(pattern=PERSONA_NAME_PATTERN, max_length=40, description="Persona id.")
]


@router.get("/observations", response_model=ObservationsPublic, summary="The 72 observations")
async def observations() -> ObservationsPublic:
    return ObservationsPublic(data=list(all_observations()))


@router.get("/personas", response_model=PersonasPublic, summary="List personas")
async def list_personas(personas: PersonasDep) -> PersonasPublic:
    data = [public(p) for p in await personas.all()]
    return PersonasPublic(data=data, count=len(data))


@router.post(
    "/personas", response_model=PersonaPublic, status_code=201, summary="Create a custom persona"
)
async def create_persona(body: PersonaCreate, personas: PersonasDep) -> PersonaPublic:
    return public(await personas.create(body))


@router.get("/personas/{name}", response_model=PersonaPublic, summary="One persona")
async def get_persona(name: PersonaName, personas: PersonasDep) -> PersonaPublic:
    return public(await personas.get(name))


@router.delete("/personas/{name}", status_code=204, summary="Delete a custom persona")
async def delete_persona(
    name: PersonaName, personas: PersonasDep, databases: DatabasesDep
) -> Response:
    await personas.delete(name)
    await databases.delete_all(name)
    return Response(status_code=204)


@router.post(
    "/personas/{name}/infusions",
    response_model=InfusionJob,
    status_code=202,
    summary="Start (or resume) building the persona's behaviour database (section 4.3.2)",
)
async def start_infusion(
    name: PersonaName, body: InfusionRequest, jobs: InfusionJobsDep
) -> InfusionJob:
    return await jobs.start(name, body)


@router.get(
    "/personas/{name}/infusions/{job_id}",
    response_model=InfusionJob,
    summary="Progress of an infusion job",
)
async def infusion(
    name: PersonaName,
    job_id: Annotated[str, Path(max_length=64)],
    jobs: InfusionJobsDep,
) -> InfusionJob:
    return await jobs.get(name, job_id)


@router.get(
    "/personas/{name}/database",
    response_model=BehaviourDatabasePublic,
    summary="The persona's behaviour database (complete, or a 409)",
)
async def database(
    name: PersonaName,
    personas: PersonasDep,
    databases: DatabasesDep,
    settings: SettingsDep,
    version: Annotated[
        str | None, Query(max_length=64, description="A version; the newest if omitted.")
    ] = None,
) -> BehaviourDatabasePublic:
    persona = await personas.get(name)
    return await databases.get(persona.name, version, settings.llm_model)
