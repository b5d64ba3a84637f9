"""`POST /classify`: is this command clear, ambiguous or infeasible for this robot here?"""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, Request

from services.clara.decision_mapping import classify_response
from services.clara.dependencies import ClaraDep, DialoguesDep, GateDep, ProfilesDep, SettingsDep
from services.clara.engine.pipeline import ClaraOptions
from services.clara.llm_errors import llm_guard
from shared.disconnect import unless_disconnected
from shared.models.clara import ClassifyRequest, ClassifyResponse

router = APIRouter(tags=["classify"])


@router.post("/classify", response_model=ClassifyResponse, summary="Classify a command")
async def classify(
    body: ClassifyRequest,
    clara: ClaraDep,
    profiles: ProfilesDep,
    dialogues: DialoguesDep,
    settings: SettingsDep,
    gate: GateDep,
    request: Request,
) -> ClassifyResponse:
    profile = await profiles.get(body.robot)
    threshold = await profiles.threshold(profile)
    options = ClaraOptions(
        samples=body.samples,
        grounding=body.grounding,
        grounded_text=body.grounded_text,
        max_plan_tokens=settings.max_plan_tokens,
        max_text_tokens=settings.max_text_tokens,
    )
    async with gate.interactive(), llm_guard(settings.decision_timeout_s):
        decision = await asyncio.wait_for(
            unless_disconnected(
                request,
                clara.classify(profile, body.goal, body.scene, threshold, options, seed=body.seed),
            ),
            settings.decision_timeout_s,
        )
    session_id = None
    if body.session and decision.label == "ambiguous":
        response = classify_response(decision)
        session_id = await dialogues.create(
            {
                "robot": body.robot,
                "goal": body.goal,
                "scene": body.scene.model_dump(),
                "samples": body.samples,
                "grounding": body.grounding,
                "grounded_text": body.grounded_text,
                "seed": body.seed,
                "status": "open",
                "turns": [{"question": decision.question, "answer": None}],
                "last": response.model_dump(),
            }
        )
    return classify_response(decision, session_id)
