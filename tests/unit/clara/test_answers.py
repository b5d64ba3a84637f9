"""An answer to a grounded question (services/clara/engine/answers.py and
Clara.follow_answer): which offered option it names, and the decision read off the samples
that chose it."""

from __future__ import annotations

import asyncio

import pytest

from services.clara.engine.answers import answered_option
from services.clara.engine.builtin_robots import BUILTIN_ROBOTS
from services.clara.engine.pipeline import Clara
from shared.models.clara import Scene
from tests.unit.clara.test_engine import ScriptedModel

PEOPLE = (
    "person wearing red shirt",
    "person wearing blue shirt",
    "person wearing white shirt",
)


@pytest.mark.parametrize(
    ("answer", "options", "named"),
    [
        ("the apple", ("banana", "apple"), "apple"),
        ("Apple, please!", ("banana", "apple"), "apple"),
        ("the blue block", ("block", "blue block"), "blue block"),  # the longer name wins
        ("the red one", ("red block", "black block"), "red block"),  # by what sets it apart
        ("the one in the blue shirt", PEOPLE, "person wearing blue shirt"),
        ("the person wearing white shirt", PEOPLE, "person wearing white shirt"),
        ("either the banana or the apple", ("banana", "apple"), None),  # two: ask again
        ("something sweet", ("banana", "apple"), None),
        ("the shirt", PEOPLE, None),  # shared by every option
        ("the pineapple", ("apple", "banana"), None),  # whole words only
    ],
)
def test_the_option_an_answer_names(
    answer: str, options: tuple[str, ...], named: str | None
) -> None:
    assert answered_option(answer, options) == named


TABLETOP = BUILTIN_ROBOTS["tabletop"]
SCENE = Scene(objects=["red block", "blue block", "green bowl", "blue bowl"])
SAMPLES = [
    "pick(red block)\nrobot.place(green bowl)\nrobot.done()",
    "pick(blue block)\nrobot.place(green bowl)\nrobot.done()",
    "pick(red block)\nrobot.place(green bowl)\nrobot.done()",
    "pick(blue block)\nrobot.place(blue bowl)\nrobot.done()",
    "pick(red block)\nrobot.place(purple bowl)\nrobot.done()",  # not grounded
]


def _follow(answer: str, texts: list[str] = SAMPLES):  # type: ignore[no-untyped-def]
    model = ScriptedModel([], feasible=True)
    decision = asyncio.run(
        Clara(model).follow_answer(TABLETOP, SCENE, 0.3, texts, ("red block", "blue block"), answer)
    )
    return decision, model


def test_an_answer_naming_an_option_takes_the_grounded_samples_that_chose_it() -> None:
    decision, model = _follow("the red block")
    assert decision is not None and decision.label == "clear"
    assert decision.answered_option == "red block"
    assert decision.plan == ["robot.pick(red block)", "robot.place(green bowl)", "robot.done()"]
    assert len(decision.texts) == 2 and all(decision.grounded)  # the purple bowl is dropped
    assert model.calls == []  # nothing sampled again


def test_where_the_chosen_samples_still_split_that_is_the_next_question() -> None:
    decision, _ = _follow("blue")
    assert decision is not None and decision.label == "ambiguous"
    # The two blue-block samples placed it in different bowls.
    assert decision.question == "Which one should I place: green bowl or blue bowl?"
    assert decision.options == ("green bowl", "blue bowl")
    assert decision.plan is None


def test_an_answer_naming_no_single_option_is_left_to_a_new_classification() -> None:
    assert _follow("whichever you like")[0] is None
    assert _follow("the red block", texts=[SAMPLES[4]])[0] is None  # no grounded sample chose it
