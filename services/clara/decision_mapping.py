"""Domain decision -> the wire's ClassifyResponse."""

from __future__ import annotations

from services.clara.engine.pipeline import Decision
from shared.models.clara import ClassifyResponse, ParsedAction, SamplePublic


def classify_response(decision: Decision, session_id: str | None = None) -> ClassifyResponse:
    samples = [
        SamplePublic(
            text=text,
            actions=[ParsedAction(action=a.action, argument=a.argument) for a in plan.actions],
            parse_error=plan.error,
            grounded=flag,
        )
        for text, plan, flag in zip(decision.texts, decision.plans, decision.grounded, strict=True)
    ]
    return ClassifyResponse(
        label=decision.label,  # type: ignore[arg-type]
        sigma=round(decision.sigma, 6),
        threshold=decision.threshold,
        samples=samples,
        unparseable=decision.unparseable,
        plan=decision.plan,
        feasibility=decision.feasibility,
        explanation=decision.explanation,
        question=decision.question,
        options=list(decision.options),
        answered_option=decision.answered_option,
        session_id=session_id,
        timing_ms={k: round(v, 2) for k, v in decision.timing_ms.items()},
    )
