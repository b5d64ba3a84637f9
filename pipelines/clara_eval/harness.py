"""One pass over a labelled file: thresholds from the calibration file (per robot, the
chosen percentile of CLARA's sigma over its clear commands), then for every test command
CLARA's decision with and without grounding, the uncertainty baselines, the classification
baselines and the ablations of Table 3.4: without context sampling (sigma on the baselines'
samples of one fixed prompt) and, optionally, without the uncertainty-aware prefix. Each
command's record is independent, so a run can be resumed."""

from __future__ import annotations

import random
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from pipelines.clara_eval.baselines import classification_baselines, quantification_scores
from pipelines.clara_eval.dataset import LabelledCommand
from pipelines.clara_eval.knowno import decide, multiple_choice
from pipelines.clara_eval.memo_model import MemoModel
from pipelines.clara_eval.metrics import percentile_threshold
from services.clara.engine.action_grammar import grounded, parse_plan
from services.clara.engine.builtin_robots import BUILTIN_ROBOTS
from services.clara.engine.grounded_text import disagreement, scene_entities
from services.clara.engine.pipeline import Clara, ClaraOptions, Decision
from shared.models.clara import RobotProfileCreate, Scene

Progress = Callable[[int, int, dict[str, Any]], None]


@dataclass(frozen=True)
class HarnessOptions:
    samples: int = 10
    percentile: float = 80.0
    max_plan_tokens: int = 40
    max_text_tokens: int = 32
    ablations: bool = False  # w/o UAP: one more batch of H samples per command
    # Answer CLARA's grounded question on ambiguous commands with one of its options and
    # decide again: as a session serves it and, with `resample`, the seed's way (one more
    # batch of H samples per such command).
    dialogue: bool = True
    resample: bool = True
    seed: int = 0

    def clara(self, **changes: Any) -> ClaraOptions:
        base = {
            "samples": self.samples,
            "max_plan_tokens": self.max_plan_tokens,
            "max_text_tokens": self.max_text_tokens,
        }
        return ClaraOptions(**{**base, **changes})


def _robots(names: set[str]) -> dict[str, RobotProfileCreate]:
    return {n: BUILTIN_ROBOTS[n] for n in names}


async def calibrate(
    clara: Clara,
    commands: Sequence[LabelledCommand],
    options: HarnessOptions,
    progress: Progress | None = None,
) -> dict[str, dict[str, float]]:
    """Per robot: {threshold, examples, percentile}, from the clear commands only."""
    sigmas: dict[str, list[float]] = {}
    clear = [c for c in commands if c.label == "clear"]
    robots = _robots({c.robot for c in clear})
    for i, command in enumerate(clear):
        dispersion, _ = await clara.uncertainty(
            robots[command.robot], command.goal, command.scene, options.clara(), seed=i
        )
        sigmas.setdefault(command.robot, []).append(dispersion.sigma)
        if progress:
            progress(i + 1, len(clear), {"robot": command.robot, "sigma": dispersion.sigma})
    return {
        robot: {
            "threshold": percentile_threshold(values, options.percentile),
            "examples": float(len(values)),
            "percentile": options.percentile,
        }
        for robot, values in sigmas.items()
    }


def _decision(decision: Decision) -> dict[str, Any]:
    return {
        "label": decision.label,
        "sigma": decision.sigma,
        "grounded_share": sum(decision.grounded) / max(len(decision.grounded), 1),
        "unparseable": decision.unparseable,
        "plan": decision.plan,
        "question": decision.question,
        "options": list(decision.options),
        "explanation": decision.explanation,
        "samples": decision.texts,
    }


async def evaluate_command(
    model: MemoModel,
    command: LabelledCommand,
    thresholds: dict[str, float],
    options: HarnessOptions,
    seed: int,
    knowno_quantile: float | None = None,
) -> dict[str, Any]:
    """Every method's decision on one command. `knowno_quantile`: KnowNo's conformal
    threshold (knowno.py), None to leave it out."""
    robot = BUILTIN_ROBOTS[command.robot]
    clara = Clara(model)
    threshold = thresholds[command.robot]
    started = time.perf_counter()
    model.forget_completions()
    ours = await clara.classify(
        robot, command.goal, command.scene, threshold, options.clara(grounding=True), seed
    )
    # The seed's method: no grounding, and the question and reason as the model writes them.
    paper = await clara.classify(
        robot,
        command.goal,
        command.scene,
        threshold,
        options.clara(grounding=False, grounded_text=False),
        seed,
    )
    quantification = await quantification_scores(
        model, robot, command.goal, command.scene, options.samples, seed, options.max_plan_tokens
    )
    classified = await classification_baselines(model, robot, command.goal, command.scene)
    record: dict[str, Any] = {
        "index": command.index,
        "robot": command.robot,
        "label": command.label,
        "goal": command.goal,
        "source_scene": command.source_scene,
        "scene": command.scene.model_dump(),
        "actions": list(robot.actions),
        "threshold": threshold,
        "clara_grounded": _decision(ours),
        "clara": _decision(paper),
        "scores": {
            "clara_sigma": paper.sigma,
            # Grounding as a score: ungrounded majorities rank above every grounded command.
            "clara_sigma_grounded": paper.sigma
            + (0.0 if _decision(paper)["grounded_share"] >= 0.5 else 10.0),
            "entropy": quantification.entropy,
            "normalised_entropy": quantification.normalised_entropy,
            "semantic_entropy": quantification.semantic_entropy,
            "lexical_similarity": quantification.lexical_similarity,
            "clara_sigma_no_context_sampling": quantification.sigma_without_context_sampling,
        },
        "semantic_clusters": quantification.clusters,
        "inner_monologue": {
            "label": classified["inner_monologue"][0],
            "read": classified["inner_monologue"][1],
        },
        "clam": {"label": classified["clam"][0], "read": classified["clam"][1]},
    }
    if knowno_quantile is not None:
        # On the same H samples as CLARA's (the memo answers them again).
        choice = await multiple_choice(model, robot, command.goal, command.scene, ours.plans)
        record["knowno"] = decide(choice, knowno_quantile)
        record["scores"]["knowno"] = record["knowno"]["uncertainty"]
    if options.dialogue and command.label == "ambiguous" and ours.options:
        record["dialogue"] = await _answer_once(
            clara, robot, command, threshold, ours, options, seed
        )
    if options.ablations:
        no_prefix, _ = await clara.uncertainty(
            robot,
            command.goal,
            command.scene,
            options.clara(uncertainty_prefix=False),
            seed,
        )
        record["scores"]["clara_sigma_no_prefix"] = no_prefix.sigma
    record["seconds"] = time.perf_counter() - started
    return record


def plan_arguments(plan: Sequence[str] | None) -> list[str]:
    """The arguments of a plan's `robot.x(y)` lines, lowercased."""
    parsed = parse_plan("\n".join(plan or ()))
    return [a.argument.lower() for a in parsed.actions if a.argument]


def _takes(decision: Decision, option: str, offered: Sequence[str]) -> bool:
    """Clear, and the plan takes the option and none of the others offered."""
    arguments = plan_arguments(decision.plan)
    others = {o.lower() for o in offered} - {option.lower()}
    return decision.label == "clear" and option.lower() in arguments and not others & set(arguments)


async def _answer_once(
    clara: Clara,
    robot: RobotProfileCreate,
    command: LabelledCommand,
    threshold: float,
    asked: Decision,
    options: HarnessOptions,
    seed: int,
) -> dict[str, Any]:
    """One scripted turn: the answer "the <option>" for an option drawn by the seed. Two
    ways on: as the service answers a session (read off the samples that chose the option,
    engine/answers.py), and the seed's way (CLARA again with the dialogue in the prompt),
    which measures whether the planner itself reads answers."""
    option = random.Random(seed).choice(asked.options)
    answer = f"the {option}"
    assert asked.question is not None
    served = await clara.follow_answer(
        robot, command.scene, threshold, asked.texts, asked.options, answer
    )
    resampled = None
    if options.resample or served is None:
        resampled = await clara.classify(
            robot,
            command.goal,
            command.scene,
            threshold,
            options.clara(grounding=True),
            seed,
            dialogue=[(asked.question, answer)],
        )
    served = served or resampled
    assert served is not None
    turn: dict[str, Any] = {
        "question": asked.question,
        "answer": answer,
        "option": option,
        "served": _decision(served),
        "served_from_samples": served.answered_option is not None,
        "served_followed": _takes(served, option, asked.options),
    }
    if options.resample and resampled is not None:
        turn["resampled"] = _decision(resampled)
        turn["resampled_followed"] = _takes(resampled, option, asked.options)
    return turn


def stored_decision(record: dict[str, Any], robot: RobotProfileCreate) -> Decision:
    """CLARA + grounding's decision as a record stored it, with the question's options read
    again off its samples where the record predates them (the options are those of the
    samples' split exactly when the stored question is that split's question)."""
    stored = record["clara_grounded"]
    scene = Scene(**record["scene"])
    plans = [parse_plan(t) for t in stored["samples"]]
    entities = scene_entities(scene)
    options = tuple(stored.get("options", ()))
    if "options" not in stored and stored["label"] == "ambiguous":
        split = disagreement(plans, robot, scene)
        if split is not None and split.question() == stored["question"]:
            options = split.options
    return Decision(
        label=stored["label"],
        sigma=stored["sigma"],
        threshold=record["threshold"],
        texts=list(stored["samples"]),
        plans=plans,
        grounded=[grounded(p, robot.actions, entities, robot.argument_types) for p in plans],
        plan=stored["plan"],
        explanation=stored["explanation"],
        question=stored["question"],
        options=options,
    )


async def augment_record(
    model: MemoModel,
    record: dict[str, Any],
    command: LabelledCommand,
    options: HarnessOptions,
    seed: int,
    knowno_quantile: float | None,
) -> dict[str, Any]:
    """The methods a stored record lacks (KnowNo, the dialogue turn or its seed's way), on
    its stored samples: the first decisions are not sampled again."""
    robot = BUILTIN_ROBOTS[command.robot]
    ours = stored_decision(record, robot)
    started = time.perf_counter()
    model.forget_completions()
    if knowno_quantile is not None and "knowno" not in record:
        choice = await multiple_choice(model, robot, command.goal, command.scene, ours.plans)
        record["knowno"] = decide(choice, knowno_quantile)
        record["scores"]["knowno"] = record["knowno"]["uncertainty"]
    wants_turn = options.dialogue and command.label == "ambiguous" and ours.label == "ambiguous"
    # A turn measured as served only (--no-resample) gets the seed's way added; its stored
    # served half is kept (where that half had to sample, another machine's numerics
    # would sample it differently).
    turn = record.get("dialogue")
    lacks_turn = turn is None or (options.resample and "resampled" not in turn)
    if wants_turn and ours.options and lacks_turn:
        again = await _answer_once(
            Clara(model), robot, command, record["threshold"], ours, options, seed
        )
        record["dialogue"] = again if turn is None else {**again, **turn}
    record["augment_seconds"] = time.perf_counter() - started
    return record
