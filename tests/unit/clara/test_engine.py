"""CLARA's domain core without HTTP: the action grammar, Eq. 3.5, the sampled prompts, the
yes/no reading, and the decision flow on a scripted language model (a unit-test double)."""

import asyncio
import random

import numpy as np
import pytest

from services.clara.engine.action_grammar import grounded, parse_plan
from services.clara.engine.builtin_robots import BUILTIN_ROBOTS
from services.clara.engine.feasibility import boundary, reads_yes
from services.clara.engine.language_model import Completion
from services.clara.engine.pipeline import Clara, ClaraOptions
from services.clara.engine.prompting import UNCERTAINTY_PREFIX, sampled_prompt
from services.clara.engine.uncertainty import context_sampling_sigma, pairwise_dispersion
from shared.models.clara import Scene

SCENE = Scene(objects=["red block", "blue block", "green bowl"])


def test_plans_parse_until_done_and_failures_are_reported() -> None:
    plan = parse_plan(
        "pick(red block)\nrobot action: robot.place(green bowl)\n"
        "robot action: robot.done()\nrobot action: robot.pick(x)"
    )
    assert [(a.action, a.argument) for a in plan.actions] == [
        ("pick", "red block"),
        ("place", "green bowl"),
    ]
    assert plan.ok
    assert parse_plan("I think the robot should wait").error is not None
    assert not parse_plan("").ok


def test_grounding_needs_known_actions_and_scene_entities() -> None:
    actions = ["pick", "place"]
    entities = {"object": SCENE.objects}
    assert grounded(parse_plan("pick(red block)\nrobot.place(green bowl)"), actions, entities)
    assert not grounded(parse_plan("pick(purple block)"), actions, entities)
    assert not grounded(parse_plan("heat(red block)"), actions, entities)


def test_an_argument_must_be_of_the_kind_its_action_takes() -> None:
    entities = {"object": ["bread", "cup"], "person": ["person in red"], "place": ["kitchen"]}
    grab = parse_plan("grab(person in red)")
    assert grounded(grab, ["grab"], entities)  # untyped: anything in the scene
    assert not grounded(grab, ["grab"], entities, {"grab": "object"})
    assert grounded(parse_plan("grab(cup)"), ["grab"], entities, {"grab": "object"})


def test_eq_3_5_on_the_toy_distance_matrix() -> None:
    # Three points whose pairwise distances are 2.5, 1.7, 2.3 (App. A.4): sigma = 2.1667.
    a, b = np.array([0.0, 0.0]), np.array([2.5, 0.0])
    x = (2.5**2 + 1.7**2 - 2.3**2) / (2 * 2.5)
    c = np.array([x, np.sqrt(1.7**2 - x**2)])
    assert pairwise_dispersion(np.stack([a, b, c])) == pytest.approx((2.5 + 1.7 + 2.3) / 3)


def _embed_one_hot(texts: list[str]) -> np.ndarray:
    return np.eye(len(texts), dtype=np.float32) if texts else np.zeros((0, 1))


async def _embed(texts: list[str]) -> np.ndarray:
    return _embed_one_hot(texts)


def test_sigma_is_zero_when_samples_agree_and_grows_with_disagreement() -> None:
    same = [parse_plan("pick(red block)")] * 4
    mixed = [
        parse_plan(t)
        for t in ("pick(red block)", "pick(blue block)", "pick(red block)", "place(green bowl)")
    ]
    low = asyncio.run(context_sampling_sigma(same, _embed)).sigma
    high = asyncio.run(context_sampling_sigma(mixed, _embed)).sigma
    assert low == 0.0 and high > 0.5


def test_sampled_prompts_vary_context_and_keep_the_prefix() -> None:
    robot = BUILTIN_ROBOTS["tabletop"]
    rng = random.Random(0)
    prompts = [sampled_prompt(robot, "pick a block", SCENE, rng) for _ in range(8)]
    assert len(set(prompts)) > 1
    assert all(f"task: {UNCERTAINTY_PREFIX}pick a block" in p for p in prompts)
    assert all(p.endswith("robot action: robot.") for p in prompts)
    plain = sampled_prompt(robot, "pick a block", SCENE, rng, prefix=False, sample_context=False)
    assert UNCERTAINTY_PREFIX not in plain
    assert plain.count("task:") == len(robot.demonstrations) + 1


@pytest.mark.parametrize(
    ("text", "alternatives", "yes"),
    [
        (" Yes, I can.", None, True),
        (" No.", None, False),
        (" I cannot do that", None, False),
        (" maybe", {" Yes": -0.2, " No": -2.0}, True),
        (" maybe", {" No": -0.1, " Yes": -3}, False),
    ],
)
def test_yes_no_reading(text: str, alternatives: dict[str, float] | None, yes: bool) -> None:
    assert reads_yes(text, alternatives) is yes


def test_anchored_reading_removes_the_models_prior_towards_no() -> None:
    # A model that says "No" to everything, but less so to feasible goals.
    goal = {" No": -1.02, " Yes": -1.27}  # log-odds -0.25
    can, cannot = {" No": -1.0, " Yes": -1.2}, {" No": -0.7, " Yes": -2.2}  # -0.2, -1.5
    line = boundary(can, cannot)
    assert line == pytest.approx(-0.85)
    assert reads_yes(" No.", goal) is False
    assert reads_yes(" No.", goal, line) is True
    assert reads_yes(" No.", {" No": -0.7, " Yes": -2.0}, line) is False
    assert boundary(cannot, can) is None  # anchors in the wrong order: not trusted


class ScriptedModel:
    """Answers plan prompts from a list and classification prompts by their last line."""

    def __init__(self, plans: list[str], feasible: bool) -> None:
        self.plans = plans
        self.feasible = feasible
        self.calls: list[int] = []

    async def complete(
        self,
        prompts,
        *,
        max_tokens,
        temperature,
        stop,
        seed=None,  # type: ignore[no-untyped-def]
        logprobs=None,
    ):
        self.calls.append(len(prompts))
        last = prompts[0].rsplit("\n", 1)[-1]
        if last.startswith("robot action"):
            return [Completion(self.plans[i % len(self.plans)]) for i in range(len(prompts))]
        if last.startswith("answer"):  # the goal's prompt and the content-free one
            return [Completion(" Yes." if self.feasible else " No.") for _ in prompts]
        if last.startswith("question"):
            return [Completion("tell me which block")]
        return [Completion("the goal does not say which block")]

    async def embed(self, texts: list[str]) -> np.ndarray:
        return _embed_one_hot(texts)


def _decide(  # type: ignore[no-untyped-def]
    plans: list[str], feasible: bool = True, grounding: bool = True, grounded_text: bool = True
):
    model = ScriptedModel(plans, feasible)
    decision = asyncio.run(
        Clara(model).classify(
            BUILTIN_ROBOTS["tabletop"],
            "put a block in the bowl",
            SCENE,
            threshold=0.3,
            options=ClaraOptions(samples=6, grounding=grounding, grounded_text=grounded_text),
            seed=0,
        )
    )
    return decision, model


def test_consistent_grounded_plans_are_clear_with_the_consensus_plan() -> None:
    decision, model = _decide(["pick(red block)\nrobot.place(green bowl)\nrobot.done()"])
    assert decision.label == "clear"
    assert decision.plan == ["robot.pick(red block)", "robot.place(green bowl)", "robot.done()"]
    assert model.calls == [6]  # all H samples in one batched request, nothing else asked


def test_disagreeing_plans_lead_to_a_question_about_their_options_when_feasible() -> None:
    decision, model = _decide(["pick(red block)", "pick(blue block)"], feasible=True)
    assert decision.label == "ambiguous"
    assert decision.question == "Which one should I pick: red block or blue block?"
    assert decision.options == ("red block", "blue block")
    assert decision.explanation == "my plans disagree on what to pick: red block and blue block"
    assert model.calls == [6, 3]  # the samples, then feasibility; no text generated


def test_the_seeds_generated_question_without_grounded_text() -> None:
    plans = ["pick(red block)", "pick(blue block)"]
    decision, _ = _decide(plans, feasible=True, grounded_text=False)
    assert decision.label == "ambiguous"
    assert decision.question == "Please tell me which block"
    assert decision.options == ()  # the model's own question offers no options
    assert decision.explanation == "the goal does not say which block"


def test_and_to_an_explanation_when_not() -> None:
    decision, _ = _decide(["pick(red block)", "pick(blue block)"], feasible=False)
    assert decision.label == "infeasible" and decision.question is None


def test_grounding_catches_consistent_plans_outside_the_action_set() -> None:
    consistent_but_wrong = ["heat(red block)\nrobot.done()"]
    assert _decide(consistent_but_wrong, grounding=False)[0].label == "clear"
    decision, model = _decide(consistent_but_wrong, grounding=True)
    assert decision.label == "infeasible"
    assert decision.explanation == "I can only pick and place; heat is not among them."
    assert model.calls == [6]  # decided without asking the LLM about feasibility


def test_unparseable_samples_are_counted() -> None:
    decision, _ = _decide(["nonsense", "pick(red block)"])
    assert decision.unparseable == 3


def test_samples_agreeing_on_something_absent_rule_infeasible_without_asking() -> None:
    decision, model = _decide(["pick(purple cube)\nrobot.place(green bowl)"], feasible=True)
    assert decision.label == "infeasible"
    assert decision.explanation is not None
    assert decision.explanation.startswith("I see no purple cube here; I see ")
    assert model.calls == [6]  # the feasibility question is not asked


def test_an_absent_thing_beside_real_options_is_still_a_question() -> None:
    plans = ["pick(purple cube)", "pick(red block)", "pick(purple cube)", "pick(blue block)"]
    plans += ["pick(purple cube)", "pick(purple cube)"]  # 4 of the 6 samples reach for it
    decision, _ = _decide(plans, feasible=True)
    assert decision.label == "ambiguous"
    assert decision.question == "Which one should I pick: red block or blue block?"


def test_the_wire_decision_carries_the_question_s_options() -> None:
    from services.clara.decision_mapping import classify_response

    decision, _ = _decide(["pick(red block)", "pick(blue block)"], feasible=True)
    wire = classify_response(decision, session_id="s1")
    assert wire.question == decision.question
    assert wire.options == ["red block", "blue block"]
    assert wire.session_id == "s1"
