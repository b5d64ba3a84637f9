"""Dialogue sessions (section 3.8.2, App. A.4): answer the robot's question; the answer is
appended to the prompt and the command is classified again, until it is clear, infeasible
or the robot has asked its maximum of questions."""

from __future__ import annotations

import asyncio
from typing import Annotated, Any

from fastapi import APIRouter, Path, Request

from services.clara.decision_mapping import classify_response
from services.clara.dependencies import ClaraDep, DialoguesDep, GateDep, ProfilesDep, SettingsDep
from services.clara.engine.pipeline import ClaraOptions
from services.clara.llm_errors import llm_guard
from shared.disconnect import unless_disconnected
from shared.models.clara import AnswerRequest, DialoguePublic, Scene
from shared.problem import ProblemError

router = APIRouter(prefix="/sessions", tags=["sessions"])
SessionId = Annotated[str, Path(min_length=1, max_length=64, description="Session id.")]


def _public(record: dict[str, Any]) -> DialoguePublic:
    return DialoguePublic.model_validate(record)


@router.get("/{session_id}", response_model=DialoguePublic, summary="A dialogue session")
async def get(session_id: SessionId, dialogues: DialoguesDep) -> DialoguePublic:
    return _public(await dialogues.get(session_id))


@router.post(
    "/{session_id}/answer", response_model=DialoguePublic, summary="Answer the robot's question"
)
async def answer(
    session_id: SessionId,
    body: AnswerRequest,
    clara: ClaraDep,
    profiles: ProfilesDep,
    dialogues: DialoguesDep,
    settings: SettingsDep,
    gate: GateDep,
    request: Request,
) -> DialoguePublic:
    record = await dialogues.get(session_id)
    if record["status"] != "open":
        raise ProblemError(409, f"session is {record['status']}; start a new one")
    record["turns"][-1]["answer"] = body.answer
    profile = await profiles.get(record["robot"])
    threshold = await profiles.threshold(profile)
    dialogue = [(t["question"], t["answer"]) for t in record["turns"]]
    options = ClaraOptions(
        samples=record["samples"],
        grounding=record["grounding"],
        grounded_text=record.get("grounded_text", True),  # sessions opened before the field
        max_plan_tokens=settings.max_plan_tokens,
        max_text_tokens=settings.max_text_tokens,
    )
    last = record["last"]
    async with gate.interactive(), llm_guard(settings.decision_timeout_s):
        # An answer naming one of a grounded question's options is read off the samples
        # asked about (engine/answers.py); any other is classified again with the dialogue.
        decision = (
            await clara.follow_answer(
                profile,
                Scene(**record["scene"]),
                threshold,
                [sample["text"] for sample in last["samples"]],
                last.get("options", []),  # sessions opened before the field
                body.answer,
            )
            if options.grounded_text and last.get("options")
            else None
        )
        if decision is None:
            decision = await asyncio.wait_for(
                unless_disconnected(
                    request,
                    clara.classify(
                        profile,
                        record["goal"],
                        Scene(**record["scene"]),
                        threshold,
                        options,
                        seed=record["seed"],
                        dialogue=dialogue,
                    ),
                ),
                settings.decision_timeout_s,
            )
    record["last"] = classify_response(decision, session_id).model_dump()
    if decision.label == "ambiguous":
        if len(record["turns"]) >= settings.max_questions:
            record["status"] = "gave_up"
        else:
            record["turns"].append({"question": decision.question, "answer": None})
    else:
        record["status"] = decision.label
    await dialogues.save(record)
    return _public(record)
