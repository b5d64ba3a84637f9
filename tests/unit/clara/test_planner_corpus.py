"""The adapted planner's corpus (pipelines/clara_planner): CLARA's own prompts, plans that
ground where the goal is feasible and reach outside the robot where it is not, and never a
goal of the labelled files."""

from __future__ import annotations

from collections import Counter

import pytest

from pipelines.clara_planner.corpus import EXAMPLE_KINDS, examples, excluded_goals, normalise
from pipelines.clara_planner.robot_kinds import KINDS
from services.clara.engine.action_grammar import grounded, parse_plan
from services.clara.engine.grounded_text import scene_entities
from services.clara.engine.prompting import UNCERTAINTY_PREFIX

CORPUS = list(examples(seed=11, count=600))


def _grounded(example) -> bool:  # type: ignore[no-untyped-def]
    plan = parse_plan("\n".join(example.plan) + "\nrobot.done()")
    return grounded(
        plan,
        example.profile.actions,
        scene_entities(example.scene),
        example.profile.argument_types,
    )


def test_every_kind_of_example_and_robot_is_written() -> None:
    assert set(Counter(e.kind for e in CORPUS)) == set(EXAMPLE_KINDS)
    assert {e.robot for e in CORPUS} == {k.name for k in KINDS}


def test_no_goal_of_the_labelled_files_is_ever_written() -> None:
    excluded = excluded_goals()
    assert len(excluded) > 250  # the test and calibration files were read (goals repeat)
    for e in CORPUS:
        assert normalise(e.goal) not in excluded
        for demo in e.profile.demonstrations:
            assert normalise(demo.goal) not in excluded


def test_the_prompt_is_clara_s_and_the_target_continues_it() -> None:
    for e in CORPUS:
        if e.kind == "feasibility":
            assert e.prompt.endswith("Answer in yes or no.\nanswer:")
            assert e.target == (" Yes" if e.feasible else " No")
            continue
        assert e.prompt.endswith("\nrobot action: robot.")
        assert f"task: {UNCERTAINTY_PREFIX}{e.goal}\n" in e.prompt
        # What CLARA's parser reads back from the continuation is the plan.
        parsed = parse_plan(e.target)
        assert parsed.ok
        assert [a.text() for a in parsed.actions] == [line.lower() for line in e.plan]
        assert e.target.endswith("robot.done()\n\n")  # stops at CLARA's "\n\n"


@pytest.mark.parametrize("kind", ["clear", "ambiguous"])
def test_feasible_goals_get_plans_grounded_in_the_robot_and_the_scene(kind: str) -> None:
    chosen = [e for e in CORPUS if e.kind == kind]
    assert len(chosen) > 50
    assert all(_grounded(e) for e in chosen)


def test_infeasible_goals_get_the_plan_they_would_need_which_does_not_ground() -> None:
    chosen = [e for e in CORPUS if not e.feasible]
    assert len(chosen) > 100
    assert not any(_grounded(e) for e in chosen)


def test_an_ambiguous_goal_leaves_a_choice_the_scene_offers_more_than_once() -> None:
    # The open slot's entity is not named in the goal, and the corpus spreads over the
    # candidates: one goal template is answered with different entities.
    answers: dict[tuple[str, str], set[str]] = {}
    for e in CORPUS:
        if e.kind == "ambiguous":
            answers.setdefault((e.robot, e.goal), set()).add(e.plan[0])
            assert not all(line[line.index("(") + 1 : -1] in e.goal for line in e.plan)
    assert any(len(v) > 1 for v in answers.values())


def test_one_seed_one_corpus() -> None:
    again = list(examples(seed=11, count=50))
    assert [(e.prompt, e.target) for e in again] == [(e.prompt, e.target) for e in CORPUS[:50]]
    other = list(examples(seed=12, count=50))
    assert [e.prompt for e in other] != [e.prompt for e in again]


def test_a_dialogue_answers_clara_s_question_and_the_plan_takes_the_answer() -> None:
    chosen = [e for e in CORPUS if e.kind == "dialogue"]
    assert len(chosen) > 30
    for e in chosen:
        ((question, answer),) = e.dialogue
        assert f"\nrobot question: {question}\nuser answer: {answer}\n" in e.prompt
        options = question.split(": ", 1)[1].rstrip("?").replace(" or ", ", ").split(", ")
        entities = {n for names in scene_entities(e.scene).values() for n in names}
        assert len(options) >= 2 and set(options) <= entities
        (named,) = [o for o in options if o in answer]  # the answer names one option
        assert _grounded(e)
        arguments = [line[line.index("(") + 1 : -1] for line in e.plan]
        assert named in arguments
        assert not set(options) - {named} & set(arguments)
    # The answer is not always the first option offered.
    assert len({e.dialogue[0][0].split(": ", 1)[1].split(",")[0] in e.dialogue[0][1]
                for e in chosen}) == 2  # fmt: skip
