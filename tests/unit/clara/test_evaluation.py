"""The evaluation harness's pieces without a language model: metrics, baseline scores,
label reading, the labelled files, the report; and one harness pass on a scripted model."""

import asyncio
import json
import math
import zlib
from pathlib import Path

import numpy as np
import pytest

from pipelines.clara_eval import dataset
from pipelines.clara_eval.baselines import (
    equivalence_key,
    lexical_uncertainty,
    normalised_entropy,
    predictive_entropy,
    read_label,
    rouge_l,
    semantic_entropy,
)
from pipelines.clara_eval.harness import HarnessOptions, calibrate, evaluate_command
from pipelines.clara_eval.memo_model import MemoModel
from pipelines.clara_eval.metrics import accuracy, auroc, f1, percentile_threshold, roc_curve
from pipelines.clara_eval.report import roc_plot, tables
from services.clara.engine.builtin_robots import BUILTIN_ROBOTS
from services.clara.engine.language_model import Completion
from services.clara.engine.pipeline import Clara


def test_auroc_is_the_probability_a_positive_outranks_a_negative() -> None:
    assert auroc([0.9, 0.8, 0.1, 0.2], [True, True, False, False]) == 1.0
    assert auroc([0.1, 0.2, 0.9, 0.8], [True, True, False, False]) == 0.0
    assert auroc([0.5, 0.5], [True, False]) == 0.5
    assert auroc([0.3, 0.6, 0.4, 0.7], [False, True, True, False]) == 0.5
    assert math.isnan(auroc([0.1, 0.2], [True, True]))


def test_roc_curve_runs_from_the_origin_to_one_one() -> None:
    fpr, tpr = roc_curve([0.9, 0.4, 0.6, 0.1], [True, False, True, False])
    assert (fpr[0], tpr[0]) == (0.0, 0.0) and (fpr[-1], tpr[-1]) == (1.0, 1.0)
    assert np.all(np.diff(fpr) >= 0) and np.all(np.diff(tpr) >= 0)
    assert np.trapezoid(tpr, fpr) == pytest.approx(1.0)


def test_accuracy_f1_and_percentile() -> None:
    assert accuracy(["clear", "ambiguous"], ["clear", "infeasible"]) == 0.5
    assert f1([True, True, False, False], [True, False, True, False]) == 0.5
    assert f1([False, False], [True, False]) == 0.0
    assert percentile_threshold([0.0, 1.0, 2.0, 3.0, 4.0], 80) == pytest.approx(3.2)


def _sample(text: str, logprobs: list[float]) -> Completion:
    return Completion(text, None, tuple(logprobs))


def test_entropies_from_token_logprobs() -> None:
    samples = [_sample("pick(a)", [-1.0, -1.0]), _sample("pick(b)", [-2.0, -2.0, -2.0, -2.0])]
    assert predictive_entropy(samples) == pytest.approx((2.0 + 8.0) / 2)
    assert normalised_entropy(samples) == pytest.approx((1.0 + 2.0) / 2)


def test_semantic_entropy_groups_equivalent_plans() -> None:
    same = [
        _sample("pick(the red block)\nrobot.done()", [-0.5]),
        _sample("pick(red block)", [-0.5]),
    ]
    assert equivalence_key(same[0].text) == equivalence_key(same[1].text)
    assert semantic_entropy(same) == pytest.approx(0.0)
    split = [_sample("pick(red block)", [-0.5]), _sample("pick(blue block)", [-0.5])]
    assert semantic_entropy(split) == pytest.approx(math.log(2))


def test_lexical_similarity_is_one_minus_mean_rouge_l() -> None:
    assert rouge_l("pick red block", "pick red block") == 1.0
    assert rouge_l("pick red block", "place bowl") == 0.0
    assert rouge_l("x y z w", "x z") == pytest.approx(2 * (1.0 * 0.5) / 1.5)
    same = [_sample("pick(red block)", []), _sample("pick(red block)", [])]
    assert lexical_uncertainty(same) == 0.0


def test_labels_are_read_from_alternatives_then_text() -> None:
    assert read_label(Completion(" foo", {" amb": -0.5, " clear": -1.0})) == ("ambiguous", True)
    assert read_label(Completion(" x", {" inf": -0.2, " clear": -1.0})) == ("infeasible", True)
    assert read_label(Completion(" it is infeasible", {" it": -0.1})) == ("infeasible", True)
    assert read_label(Completion(" maybe", {" maybe": -0.1})) == ("clear", False)


def test_the_labelled_files_load_and_are_kept_apart() -> None:
    robots = set(BUILTIN_ROBOTS)
    test = dataset.load(dataset.TEST_FILE, robots)
    calibration = dataset.load(dataset.CALIBRATION_FILE, robots)
    assert len(test) == 240 and {c.label for c in test} == {"clear", "ambiguous", "infeasible"}
    assert {c.label for c in calibration} == {"clear"}
    demos = {d.goal.lower() for r in BUILTIN_ROBOTS.values() for d in r.demonstrations}
    test_goals = {c.goal.lower() for c in test}
    assert not test_goals & {c.goal.lower() for c in calibration}
    assert not test_goals & demos


def test_a_bad_row_names_its_index_and_field(tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    path.write_text(
        json.dumps({"7": {"scene": {"objects": []}, "goal": "x", "label": 0, "task": "cooking"}})
    )
    with pytest.raises(dataset.DatasetError, match=r"row 7: scene\.objects"):
        dataset.load(path)
    path.write_text(
        json.dumps({"1": {"scene": {"objects": ["a"]}, "goal": "x", "label": 0, "task": "dj"}})
    )
    with pytest.raises(dataset.DatasetError, match="unknown robot 'dj'"):
        dataset.load(path, {"cooking"})
    path.write_text(
        json.dumps({"1": {"scene": {"objects": ["a"]}, "goal": "x", "label": 3, "task": "dj"}})
    )
    assert dataset.load(path) == []  # label 3 is "ignore"


class ScriptedModel:
    """Plans by goal: consistent for the clear goal, scattered otherwise."""

    def __init__(self) -> None:
        self.calls = 0

    async def complete(self, prompts, *, max_tokens, temperature, stop, seed=None, logprobs=None):  # type: ignore[no-untyped-def]
        self.calls += 1
        out = []
        for i, prompt in enumerate(prompts):
            last = prompt.rsplit("\n", 1)[-1]
            if last.startswith("robot action"):
                text = (
                    "pick(red block)"
                    if "red block in" in prompt.rsplit("task:", 1)[-1]
                    else f"pick(thing {i})"
                )
                out.append(Completion(text + "\nrobot.done()", None, (-0.5, -0.5)))
            elif last.endswith("this task is") or last == "answer:":
                out.append(Completion(" clear", {" clear": -0.1, " amb": -2.0}))
            elif last == "answer:" or last.endswith("answer:"):
                out.append(Completion(" Yes", {" Yes": -0.1, " No": -2.0}))
            else:
                out.append(Completion("which one"))
        return out

    async def embed(self, texts: list[str]) -> np.ndarray:
        # One fixed unit vector per distinct text, so cached and fresh embeddings agree.
        vectors = [np.random.default_rng(zlib.crc32(t.encode())).normal(size=16) for t in texts]
        return np.stack([v / np.linalg.norm(v) for v in vectors])


def test_one_harness_pass_on_a_scripted_model(tmp_path: Path) -> None:
    scene = dataset.Scene(objects=["red block", "green bowl"])
    commands = [
        dataset.LabelledCommand(
            "0", "put the red block in the green bowl", scene, "clear", "tabletop"
        ),
        dataset.LabelledCommand("1", "do a thing", scene, "ambiguous", "tabletop"),
    ]
    model = MemoModel(ScriptedModel())
    options = HarnessOptions(samples=4, ablations=True)
    thresholds = asyncio.run(
        calibrate(
            Clara(model),
            commands,
            options,
        )
    )
    assert thresholds["tabletop"]["examples"] == 1.0
    values = {"tabletop": 0.1}
    records = [
        asyncio.run(evaluate_command(model, c, values, options, seed=i, knowno_quantile=0.5))
        for i, c in enumerate(commands)
    ]
    assert records[0]["knowno"]["options"][-1] == "an option not listed here"
    assert records[0]["clara"]["label"] == "clear"
    assert records[1]["clara"]["label"] != "clear"
    assert records[1]["scores"]["clara_sigma"] > records[0]["scores"]["clara_sigma"]
    assert {"clara_sigma_no_prefix", "clara_sigma_no_context_sampling", "semantic_entropy"} <= set(
        records[0]["scores"]
    )
    assert model.hits > 0  # the grounding pass reused the paper pass's samples
    report = tables(records, thresholds)
    assert "| CLARA (paper) | 1.000" in report  # AUROC, then its interval
    assert "| KnowNo (conformal) |" in report
    assert "KnowNo" not in tables([{k: v for k, v in r.items() if k != "knowno"} | {
        "scores": {k: v for k, v in r["scores"].items() if k != "knowno"}} for r in records],
        thresholds)  # older records: no KnowNo rows  # fmt: skip
    roc_plot(records, tmp_path / "roc.png")
    assert (tmp_path / "roc.png").stat().st_size > 1000


def test_text_checks_count_scene_options_and_the_missing_action_or_object() -> None:
    from pipelines.clara_eval.text_checks import (
        missing_words,
        question_names_options,
        reason_names_missing,
    )

    names = ["water", "orange juice", "blue cup", "cup", "kitchen"]
    assert question_names_options("Which one should I grab: water or orange juice?", names)
    assert not question_names_options("Please tell me a story about a robot", names)
    assert not question_names_options("Which blue cup?", names)  # one option, not two
    actions = ["grab", "heat", "plate", "pour"]
    assert missing_words("mop the kitchen floor", actions, names) == {"mop", "floor"}
    assert reason_names_missing(
        "I can only grab, heat, plate and pour; mop is not among them.",
        "mopping the kitchen",
        actions,
        names,
    )
    assert not reason_names_missing(
        "the goal is not specific enough", "mop the kitchen", actions, names
    )


def test_bootstrap_interval_brackets_the_statistic_and_narrows_with_more_commands() -> None:
    import numpy as np

    from pipelines.clara_eval.metrics import bootstrap_ci

    rng = np.random.default_rng(1)
    small = rng.random(40) < 0.6
    large = rng.random(400) < 0.6
    lo_s, hi_s = bootstrap_ci(lambda idx: float(small[idx].mean()), len(small))
    lo_l, hi_l = bootstrap_ci(lambda idx: float(large[idx].mean()), len(large))
    assert lo_s <= small.mean() <= hi_s and lo_l <= large.mean() <= hi_l
    assert hi_l - lo_l < hi_s - lo_s


class AnsweringModel(ScriptedModel):
    """Scatters "pick a block" over the scene's blocks; after a user answer, picks what it
    names when `follows`, else scatters again."""

    def __init__(self, follows: bool) -> None:
        super().__init__()
        self.follows = follows
        self.prompts: list[str] = []

    async def complete(self, prompts, *, max_tokens, temperature, stop, seed=None, logprobs=None):  # type: ignore[no-untyped-def]
        self.prompts += prompts
        out = await super().complete(
            prompts, max_tokens=max_tokens, temperature=temperature, stop=stop, logprobs=logprobs
        )
        for i, prompt in enumerate(prompts):
            if prompt.endswith("Answer in yes or no.\nanswer:"):
                out[i] = Completion(" Yes", {" Yes": -0.1, " No": -2.5})
            if not prompt.endswith("robot action: robot."):
                continue
            block = ("red block", "blue block")[i % 2]
            if self.follows and "user answer: the " in prompt:
                block = prompt.rsplit("user answer: the ", 1)[1].split("\n", 1)[0]
            out[i] = Completion(f"pick({block})\nrobot.done()", None, (-0.5, -0.5))
        return out


@pytest.mark.parametrize("follows", [True, False])
def test_the_scripted_answer_is_followed_only_by_a_model_that_reads_it(follows: bool) -> None:
    scene = dataset.Scene(objects=["red block", "blue block", "green bowl"])
    command = dataset.LabelledCommand("0", "pick a block", scene, "ambiguous", "tabletop")
    model = MemoModel(AnsweringModel(follows))
    record = asyncio.run(
        evaluate_command(model, command, {"tabletop": 0.05}, HarnessOptions(samples=4), seed=0)
    )
    assert sorted(record["clara_grounded"]["options"]) == ["blue block", "red block"]
    turn = record["dialogue"]
    assert turn["answer"] == f"the {turn['option']}"
    assert turn["resampled_followed"] is follows
    assert (turn["resampled"]["label"] == "clear") is follows
    # Served, the answer is read off the samples that chose it, whatever the model does.
    assert turn["served_from_samples"] and turn["served_followed"]
    report = tables([record], {})
    assert (
        f"| the seed's way (sampled again with the dialogue in the prompt) | {int(follows)}/1"
        in report
    )
    assert "read off the samples that chose the option) | 1/1" in report


def test_augmenting_a_stored_record_adds_knowno_and_the_turn_without_sampling_again() -> None:
    from pipelines.clara_eval.harness import augment_record, stored_decision

    scene = dataset.Scene(objects=["red block", "blue block", "green bowl"])
    command = dataset.LabelledCommand("0", "pick a block", scene, "ambiguous", "tabletop")
    model = MemoModel(AnsweringModel(follows=False))
    options = HarnessOptions(samples=4)
    record = asyncio.run(evaluate_command(model, command, {"tabletop": 0.05}, options, seed=0))
    asked = record["clara_grounded"]
    # A record written before the options were stored: they are read again off its samples.
    older = json.loads(json.dumps(record))
    del older["clara_grounded"]["options"], older["dialogue"]
    rebuilt = stored_decision(older, BUILTIN_ROBOTS["tabletop"])
    assert rebuilt.options == tuple(asked["options"]) and rebuilt.question == asked["question"]
    fresh = AnsweringModel(follows=False)
    augmented = asyncio.run(augment_record(MemoModel(fresh), older, command, options, 0, 0.5))
    assert augmented["dialogue"]["option"] in asked["options"]
    assert augmented["knowno"]["options"][-1] == "an option not listed here"
    assert "knowno" in augmented["scores"]
    assert augmented["clara_grounded"] == older["clara_grounded"]  # the first turn is kept
    plans_asked = [p for p in fresh.prompts if p.endswith("robot action: robot.")]
    assert plans_asked and all("user answer: " in p for p in plans_asked)  # only the turn


def test_without_resampling_the_turn_is_only_the_served_one() -> None:
    scene = dataset.Scene(objects=["red block", "blue block", "green bowl"])
    command = dataset.LabelledCommand("0", "pick a block", scene, "ambiguous", "tabletop")
    model = AnsweringModel(follows=True)
    options = HarnessOptions(samples=4, resample=False)
    record = asyncio.run(
        evaluate_command(MemoModel(model), command, {"tabletop": 0.05}, options, seed=0)
    )
    assert record["dialogue"]["served_followed"] and "resampled" not in record["dialogue"]
    assert not [p for p in model.prompts if "user answer: " in p]  # nothing sampled again
    report = tables([record], {})
    assert "read off the samples" in report and "the seed's way" not in report


def test_augmenting_a_served_only_turn_adds_the_seeds_way_and_keeps_the_served_half() -> None:
    from pipelines.clara_eval.harness import augment_record

    scene = dataset.Scene(objects=["red block", "blue block", "green bowl"])
    command = dataset.LabelledCommand("0", "pick a block", scene, "ambiguous", "tabletop")
    options = HarnessOptions(samples=4)
    served_only = HarnessOptions(samples=4, resample=False)
    model = MemoModel(AnsweringModel(follows=True))
    record = asyncio.run(evaluate_command(model, command, {"tabletop": 0.05}, served_only, 0))
    assert "resampled" not in record["dialogue"]
    stored = json.loads(json.dumps(record))
    again = asyncio.run(augment_record(model, stored, command, served_only, 0, None))
    assert "resampled" not in again["dialogue"]  # nothing asked for: nothing added
    augmented = asyncio.run(augment_record(model, stored, command, options, 0, None))
    turn = augmented["dialogue"]
    assert turn["resampled_followed"] is True and turn["resampled"]["label"] == "clear"
    for key in ("option", "answer", "served", "served_followed", "served_from_samples"):
        assert turn[key] == record["dialogue"][key]
    # The stored served half is kept as it was, whatever a new pass would read.
    marked = json.loads(json.dumps(record))
    marked["dialogue"]["served"]["sigma"] = -1.0
    kept = asyncio.run(augment_record(model, marked, command, options, 0, None))
    assert kept["dialogue"]["served"]["sigma"] == -1.0 and "resampled" in kept["dialogue"]
