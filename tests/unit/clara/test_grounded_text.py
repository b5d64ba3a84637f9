"""Questions and reasons read off CLARA's samples: they name real options and the robot's
own limits, never something outside the scene."""

from services.clara.engine.action_grammar import parse_plan
from services.clara.engine.builtin_robots import BUILTIN_ROBOTS
from services.clara.engine.grounded_text import (
    absent_consensus,
    disagreement,
    missing_capability,
    spoken_list,
)
from shared.models.clara import Scene

COOKING = BUILTIN_ROBOTS["cooking"]
KITCHEN = Scene(
    objects=["water", "orange juice", "milk", "bread", "cup"],
    people=["person in red"],
    floorplan=["kitchen"],
)


def _plans(*texts: str):  # type: ignore[no-untyped-def]
    return [parse_plan(t) for t in texts]


def test_the_question_offers_what_the_samples_chose_most_sampled_first() -> None:
    plans = _plans(
        "grab(water)\nrobot.pour(water)",
        "grab(orange juice)\nrobot.pour(orange juice)",
        "grab(water)\nrobot.pour(water)",
        "grab(milk)",
        "grab(unicorn tears)",  # not in the scene: never offered
    )
    split = disagreement(plans, COOKING, KITCHEN)
    assert split is not None and split.action == "grab"
    assert split.options == ("water", "orange juice", "milk")
    assert split.question() == "Which one should I grab: water, orange juice or milk?"


def test_people_and_places_are_asked_about_as_such() -> None:
    massage = BUILTIN_ROBOTS["massaging"]
    scene = Scene(objects=["sofa"], people=["grandmother", "boy with a cap"])
    split = disagreement(_plans("go_to(grandmother)", "go_to(boy with a cap)"), massage, scene)
    assert split is not None
    assert split.question() == "Who should I go to: grandmother or boy with a cap?"
    cleaning = BUILTIN_ROBOTS["cleaning"]
    rooms = Scene(objects=["table"], floorplan=["kitchen", "bedroom"])
    split = disagreement(_plans("clean(kitchen)", "clean(bedroom)"), cleaning, rooms)
    assert split is not None and split.question() == "Where should I clean: kitchen or bedroom?"


def test_agreeing_samples_have_no_question_to_ask() -> None:
    assert (
        disagreement(_plans("grab(water)", "grab(water)\nrobot.pour(water)"), COOKING, KITCHEN)
        is None
    )
    assert disagreement(_plans("nonsense", "grab(nothing here)"), COOKING, KITCHEN) is None


def test_options_spread_over_actions_are_still_offered() -> None:
    split = disagreement(_plans("grab(bread)", "heat(milk)"), COOKING, KITCHEN)
    assert split is not None and split.action is None
    assert split.question() == "Which one do you mean: bread or milk?"


def test_the_reason_names_the_missing_action_in_the_robots_terms() -> None:
    plans = _plans("mop(kitchen)", "mop(kitchen)\nrobot.grab(water)", "grab(cup)")
    assert (
        missing_capability(plans, COOKING, KITCHEN)
        == "I can only grab, heat, plate and pour; mop is not among them."
    )


def test_the_reason_names_the_missing_object_or_the_wrong_kind() -> None:
    absent = missing_capability(_plans("grab(chocolate cake)"), COOKING, KITCHEN)
    assert absent == "I see no chocolate cake here; I see water, orange juice, milk, bread and cup."
    person = missing_capability(_plans("grab(person in red)"), COOKING, KITCHEN)
    assert person == "I can grab only objects, and person in red is not one."
    assert missing_capability(_plans("grab(water)\nrobot.pour(water)"), COOKING, KITCHEN) is None


def test_spoken_lists() -> None:
    assert spoken_list(["a"]) == "a"
    assert spoken_list(["a", "b"]) == "a or b"
    assert spoken_list(["a", "b", "c"], "and") == "a, b and c"


def test_the_first_step_the_samples_split_on_is_asked_about_first() -> None:
    plans = _plans(
        "grab(water)\nrobot.plate(bread)",
        "grab(milk)\nrobot.plate(cup)",
        "grab(water)\nrobot.plate(orange juice)",
    )
    split = disagreement(plans, COOKING, KITCHEN)
    assert split is not None and split.action == "grab"  # not plate, though it has more


def test_a_thing_most_samples_reach_for_but_the_scene_lacks_is_the_reason() -> None:
    sushi = _plans("grab(sushi)\nrobot.plate(sushi)", "grab(sushi)", "grab(sushi)", "grab(bread)")
    assert absent_consensus(sushi, KITCHEN) == (
        "I see no sushi here; I see water, orange juice, milk, bread and cup."
    )
    # Half is not more than half; a partial name ("juice") is in the scene; the prompt's
    # own section names are no thing at all.
    assert absent_consensus(_plans("grab(sushi)", "grab(bread)"), KITCHEN) is None
    assert absent_consensus(_plans("grab(juice)", "grab(juice)"), KITCHEN) is None
    assert absent_consensus(_plans("grab(objects)", "grab(objects)"), KITCHEN) is None
