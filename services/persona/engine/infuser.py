"""The persona infuser (section 4.3.2, Fig. 4.3): an LLM writes a persona's behaviour
database in four steps, each with the seed's prompt (engine/prompts.py):

1. motion selection: the motions that fit the persona (Eq. 4.1), 0.25 M to 0.5 M of them;
2. expression integration: the face shown with each selected motion;
3. state initialisation: s_0;
4. transition estimation: s' for every (state, observation) pair (Eqs. 4.2-4.3).

Every answer is a choice among the legal labels, so the database is complete and valid by
construction. With a server that returns logprobs each label is scored by its mean token
log-probability as the continuation of the prompt, minus its score after a content-free
prompt (the persona, state and observation all "N/A": contextual calibration, so a label
the small model likes everywhere does not win everywhere). A server without logprobs gets
the prompt open, and its text is read for the first legal label, as the seed read GPT-4's.

Answers go to a store keyed by step as they come, so a job that stops (an LLM outage, a
restart) resumes where it was. An answer that cannot be had (the model unreachable after
retries, text naming no label) raises `InfusionGap` naming the step: a database with a gap
is never built."""

from __future__ import annotations

import asyncio
import re
from collections.abc import Awaitable, Callable, MutableMapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from services.persona.engine import prompts
from services.persona.engine.behaviour_database import BehaviourDatabase
from services.persona.engine.prompts import NEUTRAL_PERSONA, ChoicePrompt
from shared.domain_errors import Unavailable
from shared.models.persona import FACES, MOTIONS, RobotState, all_observations
from shared.models.persona_api import ChoiceMethod, InfusionStage

TEXT_ATTEMPTS = 3
TEXT_MAX_TOKENS = 80


class ModelUnreachable(Exception):
    """The language model did not answer (after the port's own retries)."""


class InfusionGap(Unavailable):
    """An answer the database needs could not be had; names the step."""


class ChoiceModel(Protocol):
    async def label_scores(self, prefix: str, labels: Sequence[str]) -> list[float] | None:
        """Mean token log-probability of each label as the continuation of `prefix`, or None
        when the server returns no logprobs. Raises ModelUnreachable."""

    async def complete(self, prompt: str, max_tokens: int, seed: int) -> str:
        """Greedy (seed-varied on retries) text after `prompt`. Raises ModelUnreachable."""


@dataclass(frozen=True)
class Progress:
    stage: InfusionStage
    done: int
    total: int
    method: ChoiceMethod | None


ProgressCallback = Callable[[Progress], Awaitable[None]]


def labels_in_text(text: str, labels: Sequence[str]) -> list[str]:
    """The legal labels a free-text answer names, in the order it names them."""
    found = []
    lowered = text.lower()
    for label in sorted(labels, key=len, reverse=True):  # "wave hand big" before "wave"
        match = re.search(rf"(?<![a-z]){re.escape(label)}(?![a-z])", lowered)
        if match:
            found.append((match.start(), label))
            lowered = lowered[: match.start()] + " " * len(label) + lowered[match.end() :]
    return [label for _, label in sorted(found)]


class PersonaInfuser:
    def __init__(self, model: ChoiceModel) -> None:
        self.model = model
        self.method: ChoiceMethod | None = None

    async def _scores(self, prompt: ChoicePrompt, labels: Sequence[str]) -> list[float] | None:
        candidates = [f" {label}" for label in labels]
        scores = await self.model.label_scores(prompt.prefix, candidates)
        self.method = "text" if scores is None else "logprob"
        return scores

    async def _ranked(
        self,
        prompt: ChoicePrompt,
        neutral: ChoicePrompt,
        labels: Sequence[str],
        answers: MutableMapping[str, Any],
        key: str,
    ) -> list[tuple[float, str]] | None:
        """Labels by calibrated score, best first; None in text mode."""
        scores = await self._scores(prompt, labels)
        if scores is None:
            return None
        if key not in answers:
            baseline = await self._scores(neutral, labels)
            answers[key] = baseline
        baseline = answers[key]
        return sorted(
            ((s - b, label) for s, b, label in zip(scores, baseline, labels, strict=True)),
            key=lambda pair: (-pair[0], labels.index(pair[1])),
        )

    async def _from_text(self, prompt: ChoicePrompt, labels: Sequence[str], step: str) -> list[str]:
        for attempt in range(TEXT_ATTEMPTS):
            text = await self.model.complete(prompt.free_text, TEXT_MAX_TOKENS, seed=attempt)
            if named := labels_in_text(text, labels):
                return named
        raise InfusionGap(f"{step}: {TEXT_ATTEMPTS} answers named none of {', '.join(labels)}")

    async def _one(
        self,
        prompt: ChoicePrompt,
        neutral: ChoicePrompt,
        labels: Sequence[str],
        answers: MutableMapping[str, Any],
        calibration_key: str,
        step: str,
    ) -> str:
        try:
            ranked = await self._ranked(prompt, neutral, labels, answers, calibration_key)
            if ranked is not None:
                return ranked[0][1]
            return (await self._from_text(prompt, labels, step))[0]
        except ModelUnreachable as exc:
            raise InfusionGap(f"no answer for {step}: {exc}") from None

    async def select_motions(self, persona: str, answers: MutableMapping[str, Any]) -> list[str]:
        low, high = prompts.motion_count_bounds()
        prompt, neutral = (
            prompts.motion_selection(persona),
            prompts.motion_selection(NEUTRAL_PERSONA),
        )
        ranked = await self._ranked(prompt, neutral, MOTIONS, answers, "calibration:motions")
        if ranked is not None:
            count = min(max(sum(score > 0 for score, _ in ranked), low), high)
            chosen = {label for _, label in ranked[:count]}
        else:
            named = await self._from_text(prompt, MOTIONS, "motion selection")
            chosen = set(named[:high])
            for motion in MOTIONS:  # a short list is filled up in the table's order
                if len(chosen) >= low:
                    break
                chosen.add(motion)
        return [m for m in MOTIONS if m in chosen]

    async def infuse(
        self,
        persona: str,
        answers: MutableMapping[str, Any],
        on_progress: ProgressCallback | None = None,
    ) -> tuple[BehaviourDatabase, list[str]]:
        """The behaviour database of `persona` (its description), and the selected motions.
        `answers` holds what an earlier run got (it is extended in place)."""

        async def report(stage: InfusionStage, total: int) -> None:
            if on_progress is not None:
                done = sum(1 for k in answers if not k.startswith("calibration:"))
                await on_progress(Progress(stage, done, total, self.method))

        observations = all_observations()
        if "motions" not in answers:
            await report("motion_selection", 0)
            try:
                answers["motions"] = await self.select_motions(persona, answers)
            except ModelUnreachable as exc:
                raise InfusionGap(f"no answer for the motion selection: {exc}") from None
        selected: list[str] = list(answers["motions"])
        total = 1 + len(selected) + 1 + len(selected) * len(observations)
        await report("expression_integration", total)
        for motion in selected:
            key = f"face:{motion}"
            if key not in answers:
                answers[key] = await self._one(
                    prompts.expression_integration(persona, selected, motion, FACES),
                    prompts.expression_integration(
                        NEUTRAL_PERSONA, selected, NEUTRAL_PERSONA, FACES
                    ),
                    FACES,
                    answers,
                    "calibration:faces",
                    f"the face of {motion!r}",
                )
                await report("expression_integration", total)
        states = [RobotState(motion=m, face=answers[f"face:{m}"]) for m in selected]  # type: ignore[arg-type]
        if "initial" not in answers:
            await report("initial_state", total)
            answers["initial"] = await self._one(
                prompts.initial_state(persona, selected),
                prompts.initial_state(NEUTRAL_PERSONA, selected),
                selected,
                answers,
                "calibration:initial",
                "the initial state",
            )
        neutral = prompts.transition(NEUTRAL_PERSONA, selected, NEUTRAL_PERSONA, NEUTRAL_PERSONA)
        for s, current in enumerate(selected):
            for o, observation in enumerate(observations):
                key = f"transition:{s}:{o}"
                if key in answers:
                    continue
                answers[key] = await self._one(
                    prompts.transition(
                        persona, selected, current, prompts.describe_observation(observation)
                    ),
                    neutral,
                    selected,
                    answers,
                    "calibration:transitions",
                    f"the transition from {current!r} on '{observation.describe()}'",
                )
                await report("transitions", total)
            await asyncio.sleep(0)
        database = BehaviourDatabase(
            states=tuple(states),
            initial=states[selected.index(answers["initial"])],
            transitions={
                (s, o): selected.index(answers[f"transition:{s}:{o}"])
                for s in range(len(selected))
                for o in range(len(observations))
            },
        )
        await report("complete", total)
        return database, selected
