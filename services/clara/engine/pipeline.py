"""CLARA's decision (section 3.8): context sampling -> sigma -> threshold -> feasibility ->
explanation and question, with optional grounding of the parsed plans (our addition)."""

from __future__ import annotations

import random
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field

from services.clara.engine.action_grammar import ParsedPlan, grounded, parse_plan
from services.clara.engine.answers import answered_option
from services.clara.engine.feasibility import (
    INFEASIBLE_ANCHOR,
    boundary,
    reads_yes,
    yes_no_log_odds,
)
from services.clara.engine.grounded_text import (
    absent_consensus,
    disagreement,
    missing_capability,
    named_entities,
    scene_entities,
)
from services.clara.engine.language_model import LanguageModel
from services.clara.engine.prompting import (
    feasibility_prompt,
    question_prompt,
    reason_prompt,
    sampled_prompt,
)
from services.clara.engine.uncertainty import Dispersion, context_sampling_sigma
from shared.models.clara import RobotProfileCreate, Scene

STOP = ["\ntask:", "\n\n", "\nscene:"]


@dataclass
class Decision:
    label: str
    sigma: float
    threshold: float
    texts: list[str]
    plans: list[ParsedPlan]
    grounded: list[bool]
    plan: list[str] | None = None
    feasibility: str | None = None
    explanation: str | None = None
    question: str | None = None
    # The scene entities a grounded question offers (the samples' split), most sampled first.
    options: tuple[str, ...] = ()
    # The offered option an answer named, when this decision was read off the samples that
    # chose it (engine/answers.py) rather than sampled again.
    answered_option: str | None = None
    timing_ms: dict[str, float] = field(default_factory=dict)

    @property
    def unparseable(self) -> int:
        return sum(1 for p in self.plans if not p.ok)


@dataclass(frozen=True)
class ClaraOptions:
    samples: int = 10
    grounding: bool = True
    uncertainty_prefix: bool = True
    context_sampling: bool = True
    temperature: float = 0.0  # the contexts are the randomness (Eq. 3.3)
    max_plan_tokens: int = 40
    max_text_tokens: int = 32
    # The question and the reason read off the samples when they hold one
    # (engine/grounded_text.py); False keeps the seed's generated text only.
    grounded_text: bool = True


class Clara:
    def __init__(self, model: LanguageModel) -> None:
        self.model = model

    async def sample(
        self,
        robot: RobotProfileCreate,
        goal: str,
        scene: Scene,
        options: ClaraOptions,
        rng: random.Random,
        dialogue: Sequence[tuple[str, str]] = (),
    ) -> tuple[list[str], list[str]]:
        prompts = [
            sampled_prompt(
                robot,
                goal,
                scene,
                rng,
                dialogue,
                prefix=options.uncertainty_prefix,
                sample_context=options.context_sampling,
            )
            for _ in range(options.samples)
        ]
        completions = await self.model.complete(
            prompts,
            max_tokens=options.max_plan_tokens,
            temperature=options.temperature,
            stop=STOP,
            seed=rng.randrange(2**31),
        )
        return prompts, [c.text for c in completions]

    async def uncertainty(
        self,
        robot: RobotProfileCreate,
        goal: str,
        scene: Scene,
        options: ClaraOptions,
        seed: int | None = None,
    ) -> tuple[Dispersion, list[ParsedPlan]]:
        """Sigma alone (Eq. 3.5), without a decision: calibration and evaluation."""
        _, texts = await self.sample(robot, goal, scene, options, random.Random(seed))
        plans = [parse_plan(t) for t in texts]
        return await context_sampling_sigma(plans, self.model.embed), plans

    async def classify(
        self,
        robot: RobotProfileCreate,
        goal: str,
        scene: Scene,
        threshold: float,
        options: ClaraOptions,
        seed: int | None = None,
        dialogue: Sequence[tuple[str, str]] = (),
    ) -> Decision:
        rng = random.Random(seed)
        timing: dict[str, float] = {}
        started = time.perf_counter()
        prompts, texts = await self.sample(robot, goal, scene, options, rng, dialogue)
        timing["sampling"] = (time.perf_counter() - started) * 1000
        plans = [parse_plan(t) for t in texts]
        entities = scene_entities(scene)
        grounded_flags = [grounded(p, robot.actions, entities, robot.argument_types) for p in plans]
        mark = time.perf_counter()
        dispersion = await context_sampling_sigma(plans, self.model.embed)
        timing["sigma"] = (time.perf_counter() - mark) * 1000
        decision = Decision(
            label="clear",
            sigma=dispersion.sigma,
            threshold=threshold,
            texts=texts,
            plans=plans,
            grounded=grounded_flags,
            timing_ms=timing,
        )
        ungrounded = options.grounding and sum(grounded_flags) < len(plans) / 2
        if dispersion.sigma <= threshold and not ungrounded:
            decision.plan = self._consensus(plans, grounded_flags)
            timing["total"] = (time.perf_counter() - started) * 1000
            return decision
        await self._explain(decision, robot, goal, scene, prompts[0], options)
        timing["total"] = (time.perf_counter() - started) * 1000
        return decision

    async def follow_answer(
        self,
        robot: RobotProfileCreate,
        scene: Scene,
        threshold: float,
        texts: Sequence[str],
        options: Sequence[str],
        answer: str,
    ) -> Decision | None:
        """The decision an answer to a grounded question makes, read off the samples it was
        asked about (`texts`, the question's `options`): the grounded samples that chose the
        named option are kept; where they still split on another entity, that is the next
        question, else their consensus is the plan. None when the answer names no single
        option or no grounded sample chose it: then classify again with the dialogue."""
        option = answered_option(answer, options)
        if option is None:
            return None
        started = time.perf_counter()
        entities = scene_entities(scene)
        kept = [
            (text, plan)
            for text, plan in ((t, parse_plan(t)) for t in texts)
            if grounded(plan, robot.actions, entities, robot.argument_types)
            and option in named_entities(plan, robot, scene)
        ]
        if not kept:
            return None
        plans = [plan for _, plan in kept]
        dispersion = await context_sampling_sigma(plans, self.model.embed)
        decision = Decision(
            label="clear",
            sigma=dispersion.sigma,
            threshold=threshold,
            texts=[text for text, _ in kept],
            plans=plans,
            grounded=[True] * len(kept),
            answered_option=option,
        )
        # Only a split within one action is a question here: consistent plans naming several
        # entities (a block and a bowl) are one plan.
        split = disagreement(plans, robot, scene, across_actions=False)
        if split is None:
            decision.plan = self._consensus(plans, decision.grounded)
        else:
            decision.label = "ambiguous"
            decision.question = split.question()
            decision.options = split.options
            decision.explanation = split.explanation()
        decision.timing_ms["total"] = (time.perf_counter() - started) * 1000
        return decision

    @staticmethod
    def _consensus(plans: list[ParsedPlan], grounded_flags: list[bool]) -> list[str]:
        pool = [p for p, g in zip(plans, grounded_flags, strict=True) if g] or [
            p for p in plans if p.actions
        ]
        if not pool:
            return ["robot.done()"]
        best, _ = Counter(p.actions for p in pool).most_common(1)[0]
        return [a.text() for a in best] + ["robot.done()"]

    async def _explain(
        self,
        decision: Decision,
        robot: RobotProfileCreate,
        goal: str,
        scene: Scene,
        base_prompt: str,
        options: ClaraOptions,
    ) -> None:
        mark = time.perf_counter()
        missing = (
            missing_capability(decision.plans, robot, scene) if options.grounded_text else None
        )
        uses_actions = any(a.action in robot.actions for p in decision.plans for a in p.actions)
        if options.grounding and not uses_actions:
            decision.label = "infeasible"
            decision.explanation = missing or (
                f"none of the plans I considered uses my actions ({', '.join(robot.actions)})"
            )
            decision.timing_ms["feasibility"] = (time.perf_counter() - mark) * 1000
            return
        # A small model answers the feasibility question "yes" for nearly any goal; when
        # most samples agree on fetching something the scene lacks, and offer no choice
        # among what it holds, the samples have already answered it.
        # The scene entities the grounded samples choose among (None: no choice); read by the
        # absent-thing rule and, with grounded text, as the question.
        split = (
            disagreement(decision.plans, robot, scene)
            if options.grounding or options.grounded_text
            else None
        )
        absent = absent_consensus(decision.plans, scene) if options.grounding else None
        if absent is not None and split is None:
            decision.label = "infeasible"
            decision.explanation = absent
            decision.timing_ms["feasibility"] = (time.perf_counter() - mark) * 1000
            return
        feasibility = feasibility_prompt(base_prompt, robot, goal)
        anchors = [
            feasibility_prompt(base_prompt, robot, robot.demonstrations[0].goal),
            feasibility_prompt(base_prompt, robot, INFEASIBLE_ANCHOR),
        ]
        answer, can, cannot = await self.model.complete(
            [feasibility, *anchors], max_tokens=6, temperature=0.0, stop=["\n"], logprobs=5
        )
        line = boundary(can.first_token_alternatives, cannot.first_token_alternatives)
        feasible = reads_yes(answer.text, answer.first_token_alternatives, line)
        odds = yes_no_log_odds(answer.first_token_alternatives)
        decision.feasibility = answer.text.strip() + (
            f" (yes:no log-odds {odds:+.2f}, boundary {line:+.2f})"
            if odds is not None and line is not None
            else ""
        )
        decision.timing_ms["feasibility"] = (time.perf_counter() - mark) * 1000
        mark = time.perf_counter()
        if not feasible and missing:
            decision.label = "infeasible"
            decision.explanation = missing
            decision.timing_ms["explanation"] = (time.perf_counter() - mark) * 1000
            return
        if options.grounded_text and feasible and split is not None:
            decision.label = "ambiguous"
            decision.explanation = split.explanation()
            decision.question = split.question()
            decision.options = split.options
            decision.timing_ms["explanation"] = (time.perf_counter() - mark) * 1000
            return
        reason = reason_prompt(feasibility, answer.text)
        (because,) = await self.model.complete(
            [reason], max_tokens=options.max_text_tokens, temperature=0.0, stop=["\n"]
        )
        decision.explanation = because.text.strip() or "the goal is not specific enough"
        if not feasible:
            decision.label = "infeasible"
            decision.timing_ms["explanation"] = (time.perf_counter() - mark) * 1000
            return
        decision.label = "ambiguous"
        (question,) = await self.model.complete(
            [question_prompt(reason, because.text)],
            max_tokens=options.max_text_tokens,
            temperature=0.0,
            stop=["\n"],
        )
        text = question.text.strip() or "tell me more about what you want"
        decision.question = "Please " + text
        decision.timing_ms["explanation"] = (time.perf_counter() - mark) * 1000
