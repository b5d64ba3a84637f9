"""The persona infuser over a scripted language model (a double of the LLM port only)."""

from __future__ import annotations

import asyncio
from collections.abc import Sequence
from typing import Any

import pytest

from services.persona.engine.infuser import (
    InfusionGap,
    ModelUnreachable,
    PersonaInfuser,
    labels_in_text,
)
from services.persona.engine.prompts import motion_count_bounds
from shared.models.persona import FACES, MOTIONS, all_observations


class ScoringModel:
    """Prefers labels the prompt's persona names, and otherwise the first ones listed."""

    def __init__(self, fail_after: int | None = None) -> None:
        self.calls = 0
        self.fail_after = fail_after

    async def label_scores(self, prefix: str, labels: Sequence[str]) -> list[float] | None:
        self.calls += 1
        if self.fail_after is not None and self.calls > self.fail_after:
            raise ModelUnreachable("the LLM is unreachable (ConnectError), 4 attempts")
        persona = prefix.split("System: I am ")[1].split(" robot that is interacting")[0]
        return [
            (2.0 if label.strip() in persona else 0.0) - 0.01 * i for i, label in enumerate(labels)
        ]

    async def complete(self, prompt: str, max_tokens: int, seed: int) -> str:
        raise AssertionError("a logprob model is never asked for text")


class TextModel:
    def __init__(self, answer: str) -> None:
        self.answer = answer
        self.prompts: list[str] = []

    async def label_scores(self, prefix: str, labels: Sequence[str]) -> list[float] | None:
        return None

    async def complete(self, prompt: str, max_tokens: int, seed: int) -> str:
        self.prompts.append(prompt)
        return self.answer


PERSONA = "a timid robot who likes to hide away and cry, with a scared face"


def _infuse(model: Any, answers: dict[str, Any] | None = None) -> Any:
    answers = {} if answers is None else answers
    infuser = PersonaInfuser(model)
    database, motions = asyncio.run(infuser.infuse(PERSONA, answers))
    return infuser, database, motions, answers


def test_every_state_and_observation_gets_a_legal_transition() -> None:
    infuser, database, motions, _ = _infuse(ScoringModel())
    low, high = motion_count_bounds()
    assert low <= len(motions) <= high
    assert {"hide away", "cry"} <= set(motions)
    assert [s.motion for s in database.states] == motions
    assert all(s.face in FACES for s in database.states)
    assert len(database.transitions) == len(motions) * len(all_observations())
    assert infuser.method == "logprob"


def test_a_resumed_infusion_asks_only_what_is_missing_and_builds_the_same_database() -> None:
    _, first, _, answers = _infuse(ScoringModel())
    partial = {k: v for k, v in answers.items() if not k.startswith("transition:1:")}
    model = ScoringModel()
    _, second, _, _ = _infuse(model, partial)
    assert second == first
    assert model.calls == len(all_observations())  # only the missing transitions


def test_an_unreachable_model_is_a_gap_naming_the_step_and_keeps_the_answers() -> None:
    answers: dict[str, Any] = {}
    with pytest.raises(InfusionGap, match="no answer for the transition from"):
        _infuse(ScoringModel(fail_after=30), answers)
    assert "motions" in answers and any(k.startswith("transition:") for k in answers)


def test_text_answers_are_read_for_legal_labels() -> None:
    model = TextModel("I think cross arms and then yawn fits best, with a smile")
    infuser, database, motions, _ = _infuse(model)
    assert infuser.method == "text"
    assert {"cross arms", "yawn"} <= set(motions)
    assert len(motions) >= motion_count_bounds()[0]
    assert all(s.face == "yawn" for s in database.states)  # the first face it names


def test_text_that_names_no_label_is_a_gap() -> None:
    with pytest.raises(InfusionGap, match="motion selection: 3 answers named none"):
        _infuse(TextModel("As an AI I cannot move."))


def test_labels_are_found_whole_and_in_order() -> None:
    assert labels_in_text("Wave hand big, then cry.", MOTIONS) == ["wave hand big", "cry"]
    assert labels_in_text("crying loudly", MOTIONS) == []
    assert labels_in_text("reading book face", FACES) == ["reading book"]
