"""KnowNo (Ren et al. 2023) on CLARA's tables: conformal prediction over multiple-choice
plans scored by the model's token probabilities.

The options are the distinct grounded plans among CLARA's H samples (most sampled first, at
most four), each lettered, and one more, "an option not listed here". The model reads the
lettered list after the robot's few-shot context and answers with a letter; the letters'
probabilities come from the first token's top alternatives, renormalised over the letters
(a letter outside the top five gets none: the five-alternative limit KnowNo's API had too).

Conformal calibration needs examples whose right option is known, which the labelled files
do not give. The planning corpus does (`pipelines/clara_planner/corpus.py`): a clear goal's
plan, an ambiguous goal's drawn intent, and "not listed" for an infeasible goal. The
threshold is the ceil((n+1)(1-epsilon))/n quantile of 1 - p(right option) on one corpus draw;
its coverage is measured on another. Corpus seeds here are not the adapted planner's
training or validation seeds.

A command's prediction set is every option with p >= 1 - q. One plan: clear; the "not
listed" option alone, or no grounded plan at all: infeasible; two or more, or none:
ambiguous (KnowNo asks).
"""

from __future__ import annotations

import math
import random
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from services.clara.engine.action_grammar import ParsedPlan, grounded, parse_plan
from services.clara.engine.grounded_text import scene_entities
from services.clara.engine.language_model import LanguageModel
from services.clara.engine.pipeline import Clara, ClaraOptions
from services.clara.engine.prompting import sampled_prompt
from shared.models.clara import RobotProfileCreate, Scene

LETTERS = "ABCDE"
MAX_PLANS = 4
NOT_LISTED = "an option not listed here"
# Corpus draws of their own: not the adapted planner's training (0) or validation seeds.
CALIBRATION_SEED = 2_000_003
COVERAGE_SEED = 3_000_017
CORPUS_KINDS = ("clear", "ambiguous", "infeasible")


@dataclass(frozen=True)
class MultipleChoice:
    options: tuple[str, ...]  # the lettered plans; NOT_LISTED last
    probabilities: tuple[float, ...]  # per option, summing to 1 (or all 0: no letter read)


def plan_text(plan: ParsedPlan) -> str:
    return ", ".join(a.text() for a in plan.actions)


def option_plans(plans: Sequence[ParsedPlan], robot: RobotProfileCreate, scene: Scene) -> list[str]:
    """The distinct grounded sampled plans, most sampled first."""
    entities = scene_entities(scene)
    counts = Counter(
        plan_text(p)
        for p in plans
        if p.actions and grounded(p, robot.actions, entities, robot.argument_types)
    )
    return [text for text, _ in counts.most_common(MAX_PLANS)]


def choice_prompt(
    robot: RobotProfileCreate, goal: str, scene: Scene, options: Sequence[str]
) -> str:
    """The robot's whole few-shot context (fixed order), the goal and scene, the options."""
    context = sampled_prompt(robot, goal, scene, random.Random(0), sample_context=False)
    context = context.removesuffix("\nrobot action: robot.")
    lettered = "\n".join(f"{LETTERS[i]}) {option}" for i, option in enumerate(options))
    return (
        f"{context}\nWhich of these plans does the task ask for?\n{lettered}\n"
        "Answer with one letter.\nanswer:"
    )


def letter_probabilities(alternatives: dict[str, float] | None, count: int) -> tuple[float, ...]:
    """Per option, the probability of its letter among the first token's alternatives,
    renormalised over the letters read ("A", " A" and "a" count for A)."""
    mass = [0.0] * count
    for token, logprob in (alternatives or {}).items():
        letter = token.strip().upper()
        if len(letter) == 1 and letter in LETTERS[:count]:
            mass[LETTERS.index(letter)] += math.exp(logprob)
    total = sum(mass)
    return tuple(m / total for m in mass) if total > 0 else tuple(mass)


async def multiple_choice(
    model: LanguageModel,
    robot: RobotProfileCreate,
    goal: str,
    scene: Scene,
    plans: Sequence[ParsedPlan],
) -> MultipleChoice:
    options = (*option_plans(plans, robot, scene), NOT_LISTED)
    (answer,) = await model.complete(
        [choice_prompt(robot, goal, scene, options)],
        max_tokens=1,
        temperature=0.0,
        stop=["\n"],
        logprobs=5,
    )
    return MultipleChoice(
        options, letter_probabilities(answer.first_token_alternatives, len(options))
    )


def conformal_quantile(scores: Sequence[float], level: float) -> float:
    """The ceil((n+1) level)/n empirical quantile of the nonconformity scores (1 where it
    passes the largest: every option is then kept)."""
    ranked = sorted(scores)
    k = math.ceil((len(ranked) + 1) * level)
    return 1.0 if k > len(ranked) else ranked[k - 1]


def prediction_set(choice: MultipleChoice, quantile: float) -> list[str]:
    return [
        o for o, p in zip(choice.options, choice.probabilities, strict=True) if p >= 1 - quantile
    ]


def label_of(kept: Sequence[str]) -> str:
    plans = [o for o in kept if o != NOT_LISTED]
    if len(plans) == 1 and len(kept) == 1:
        return "clear"
    if not plans and kept:
        return "infeasible"
    return "ambiguous"


def decide(choice: MultipleChoice, quantile: float) -> dict[str, Any]:
    kept = prediction_set(choice, quantile)
    only_not_listed = choice.options == (NOT_LISTED,)  # no grounded plan was sampled
    return {
        "label": "infeasible" if only_not_listed else label_of(kept),
        "set": kept,
        "options": list(choice.options),
        "probabilities": [round(p, 4) for p in choice.probabilities],
        # KnowNo as a score (AUROC): how far its belief is from one plan.
        "uncertainty": 1.0 - max(choice.probabilities[:-1], default=0.0),
    }


def right_option(choice: MultipleChoice, plan: Sequence[str]) -> str:
    """The option the corpus example's own plan is, else "not listed"."""
    wanted = plan_text(parse_plan("\n".join(plan) + "\nrobot.done()"))
    return wanted if wanted in choice.options[:-1] else NOT_LISTED


async def corpus_choices(
    model: LanguageModel,
    options: ClaraOptions,
    seed: int,
    count: int,
    progress: Callable[[int, int], None] | None = None,
) -> list[tuple[MultipleChoice, str]]:
    """`count` corpus examples (clear, ambiguous and infeasible goals): CLARA's samples on
    each, the multiple choice, and the right option."""
    from pipelines.clara_planner.corpus import examples

    chosen = []
    drawn = examples(seed, count * 3)
    for example in drawn:
        if example.kind in CORPUS_KINDS:
            chosen.append(example)
        if len(chosen) == count:
            break
    clara = Clara(model)
    out = []
    for i, example in enumerate(chosen):
        _, plans = await clara.uncertainty(
            example.profile, example.goal, example.scene, options, seed=seed + i
        )
        choice = await multiple_choice(model, example.profile, example.goal, example.scene, plans)
        out.append((choice, right_option(choice, example.plan)))
        if progress:
            progress(i + 1, len(chosen))
    return out


def nonconformity(choice: MultipleChoice, right: str) -> float:
    return 1.0 - choice.probabilities[choice.options.index(right)]


def calibration_summary(
    calibration: Sequence[tuple[MultipleChoice, str]],
    held_out: Sequence[tuple[MultipleChoice, str]],
    level: float,
) -> dict[str, Any]:
    quantile = conformal_quantile([nonconformity(c, r) for c, r in calibration], level)
    sets = [(prediction_set(c, quantile), r) for c, r in held_out]
    return {
        "level": level,
        "quantile": quantile,
        "calibration_examples": len(calibration),
        "held_out_examples": len(held_out),
        "held_out_coverage": sum(r in kept for kept, r in sets) / max(len(sets), 1),
        "held_out_mean_set_size": sum(len(kept) for kept, _ in sets) / max(len(sets), 1),
        "held_out_single_option": sum(len(kept) == 1 for kept, _ in sets) / max(len(sets), 1),
        "right_option_not_listed": sum(r == NOT_LISTED for _, r in held_out)
        / max(len(held_out), 1),
        # Every example's scores, so another level can be read off without sampling again.
        "calibration_scores": [round(nonconformity(c, r), 4) for c, r in calibration],
        "held_out_scores": [round(nonconformity(c, r), 4) for c, r in held_out],
        "held_out_options": [len(c.options) for c, _ in held_out],
    }
