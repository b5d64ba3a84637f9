"""KnowNo's pieces (pipelines/clara_eval/knowno.py): the options from CLARA's samples, the
letters' probabilities, the conformal quantile and its coverage, and the three-way label."""

from __future__ import annotations

import asyncio
import math
import random

import pytest

from pipelines.clara_eval.knowno import (
    NOT_LISTED,
    MultipleChoice,
    calibration_summary,
    conformal_quantile,
    decide,
    label_of,
    letter_probabilities,
    multiple_choice,
    option_plans,
    prediction_set,
    right_option,
)
from services.clara.engine.action_grammar import parse_plan
from services.clara.engine.builtin_robots import BUILTIN_ROBOTS
from services.clara.engine.language_model import Completion
from shared.models.clara import Scene

TABLETOP = BUILTIN_ROBOTS["tabletop"]
SCENE = Scene(objects=["red block", "blue block", "green bowl"])


def _plans(*texts: str) -> list:  # type: ignore[type-arg]
    return [parse_plan(t + "\nrobot.done()") for t in texts]


def test_options_are_the_distinct_grounded_plans_most_sampled_first() -> None:
    plans = _plans(
        "pick(blue block)",
        "pick(red block)\nrobot.place(green bowl)",
        "pick(red block)\nrobot.place(green bowl)",
        "mop(kitchen)",  # not the robot's action
        "pick(purple block)",  # not in the scene
    )
    assert option_plans(plans, TABLETOP, SCENE) == [
        "robot.pick(red block), robot.place(green bowl)",
        "robot.pick(blue block)",
    ]


def test_letters_are_read_from_the_first_token_and_renormalised() -> None:
    alternatives = {" A": math.log(0.3), "A": math.log(0.1), " b": math.log(0.2), " The": -0.5}
    probabilities = letter_probabilities(alternatives, 3)
    assert probabilities == pytest.approx((2 / 3, 1 / 3, 0.0))
    assert letter_probabilities({" The": -0.1}, 3) == (0.0, 0.0, 0.0)
    assert letter_probabilities(None, 2) == (0.0, 0.0)


def test_the_conformal_quantile_covers_at_the_level_on_exchangeable_scores() -> None:
    rng = random.Random(0)
    assert conformal_quantile([0.1, 0.2, 0.3, 0.4], 0.5) == 0.3  # ceil(5 * 0.5) = 3rd
    assert conformal_quantile([0.1, 0.2], 0.9) == 1.0  # too few: keep every option
    calibration = [rng.random() for _ in range(400)]
    held_out = [rng.random() for _ in range(4000)]
    q = conformal_quantile(calibration, 0.85)
    assert sum(s <= q for s in held_out) / len(held_out) == pytest.approx(0.85, abs=0.04)


def test_the_set_gives_the_label() -> None:
    choice = MultipleChoice(("plan a", "plan b", NOT_LISTED), (0.7, 0.2, 0.1))
    assert prediction_set(choice, 0.5) == ["plan a"]
    assert label_of(prediction_set(choice, 0.5)) == "clear"
    assert label_of(prediction_set(choice, 0.85)) == "ambiguous"  # a and b
    assert label_of([NOT_LISTED]) == "infeasible"
    assert label_of([]) == "ambiguous"  # nothing believable: ask
    assert decide(MultipleChoice((NOT_LISTED,), (1.0,)), 0.5)["label"] == "infeasible"
    assert decide(choice, 0.5)["uncertainty"] == pytest.approx(0.3)


def test_the_right_option_is_the_example_s_own_plan_or_not_listed() -> None:
    choice = MultipleChoice(("robot.pick(red block)", NOT_LISTED), (0.5, 0.5))
    assert right_option(choice, ("robot.pick(red block)",)) == "robot.pick(red block)"
    assert right_option(choice, ("robot.pick(blue block)",)) == NOT_LISTED
    summary = calibration_summary([(choice, NOT_LISTED)] * 3, [(choice, NOT_LISTED)], 0.5)
    assert summary["quantile"] == 0.5 and summary["held_out_coverage"] == 1.0


class LetterModel:
    """Answers the multiple choice with B, and records the prompt."""

    def __init__(self) -> None:
        self.prompts: list[str] = []

    async def complete(self, prompts, *, max_tokens, temperature, stop, seed=None, logprobs=None):  # type: ignore[no-untyped-def]
        self.prompts += prompts
        return [Completion(" B", {" B": -0.2, " A": -1.8, "\n": -3.0}) for _ in prompts]

    async def embed(self, texts):  # type: ignore[no-untyped-def]
        raise AssertionError("not used")


def test_the_model_answers_a_lettered_list_after_the_robot_s_context() -> None:
    model = LetterModel()
    plans = _plans("pick(red block)", "pick(blue block)", "pick(red block)")
    choice = asyncio.run(multiple_choice(model, TABLETOP, "pick a block", SCENE, plans))
    assert choice.options == ("robot.pick(red block)", "robot.pick(blue block)", NOT_LISTED)
    assert choice.probabilities[1] > choice.probabilities[0] > choice.probabilities[2] == 0.0
    (prompt,) = model.prompts
    assert TABLETOP.demonstrations[0].goal in prompt
    assert "A) robot.pick(red block)\nB) robot.pick(blue block)\nC) " + NOT_LISTED in prompt
    assert prompt.endswith("answer:")
