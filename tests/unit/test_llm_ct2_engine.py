"""The CTranslate2 engine on the real packaged model (SmolLM2-135M, int8): what the
transformers engine offers, behind the same interface, and a converted model that is not
what its manifest says stops the start with a clear error."""

import shutil
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from services.llm.engine.ct2_conversion import MANIFEST, ConvertedModelInvalid, converted_model
from services.llm.engine.ct2_generator import Ct2Generator
from services.llm.engine.ct2_scoring import Ct2Scorer
from services.llm.engine.generation import (
    GenerationCancelled,
    GenerationParams,
    PromptTooLong,
    Sample,
)
from services.llm.engine.runtime import load_engine
from shared.llm_weights import cached_checkpoint, packaged_gguf
from shared.settings.llm import LLMServerSettings

pytestmark = pytest.mark.slow
GREEDY = GenerationParams(temperature=0.0, max_tokens=8)


@pytest.fixture(scope="module")
def engine() -> Iterator[tuple[Ct2Generator, Ct2Scorer]]:
    generator, scorer = load_engine(LLMServerSettings(engine="ctranslate2", torch_threads=1))
    assert isinstance(generator, Ct2Generator) and isinstance(scorer, Ct2Scorer)
    yield generator, scorer


def test_greedy_text_matches_the_transformers_engine(engine: tuple) -> None:
    generator, _ = engine
    reference, _ = load_engine(
        LLMServerSettings(engine="transformers", torch_threads=1, dtype="float32")
    )
    prompts = ["1, 2, 3, 4,", "a, b, c, d,"]
    ours = generator.generate(prompts, GREEDY).samples
    theirs = reference.generate(prompts, GREEDY).samples
    assert [s.text for s in ours] == [s.text for s in theirs]
    assert all(s.finish_reason == "length" and len(s.token_ids) == 8 for s in ours)


def test_prompts_far_apart_in_length_decode_as_each_alone(engine: tuple) -> None:
    generator, _ = engine
    prompts = ["Hello", "A cup is on the table and the robot", "word " * 60 + "and then"]
    together = generator.generate(prompts, GREEDY).samples
    alone = [generator.generate([p], GREEDY).samples[0] for p in prompts]
    assert [s.token_ids for s in together] == [s.token_ids for s in alone]


def test_a_stop_string_ends_the_sample_before_it(engine: tuple) -> None:
    generator, _ = engine
    params = GenerationParams(temperature=0.0, max_tokens=20, stop=(", 7",))
    (sample,) = generator.generate(["1, 2, 3, 4,"], params).samples
    assert sample.finish_reason == "stop"
    assert sample.text == " 5, 6" and generator.decode(sample.token_ids) == " 5, 6"


def test_n_samples_per_prompt_seeded(engine: tuple) -> None:
    generator, _ = engine
    params = GenerationParams(n=3, temperature=1.0, max_tokens=6, seed=7)
    first = generator.generate(["The robot", "A cup"], params).samples
    again = generator.generate(["The robot", "A cup"], params).samples
    assert [(s.prompt_index, s.sample_index) for s in first] == [
        (p, j) for p in range(2) for j in range(3)
    ]
    assert [s.token_ids for s in first] == [s.token_ids for s in again]
    assert len({tuple(s.token_ids) for s in first}) > 1
    other = generator.generate(
        ["The robot", "A cup"], GenerationParams(**{**params.__dict__, "seed": 8})
    )
    assert [s.token_ids for s in other.samples] != [s.token_ids for s in first]


def test_a_nucleus_below_float32_keeps_the_top_token(engine: tuple) -> None:
    # The API allows any top_p > 0; CTranslate2 takes a float32 and refuses 0.
    generator, _ = engine
    tiny = GenerationParams(temperature=1.0, top_p=5e-324, max_tokens=4, seed=1)
    (sample,) = generator.generate(["The robot"], tiny).samples
    (greedy,) = generator.generate(
        ["The robot"], GenerationParams(temperature=0.0, max_tokens=4)
    ).samples
    assert sample.token_ids == greedy.token_ids


def test_logprobs_and_their_alternatives_sorted(engine: tuple) -> None:
    generator, _ = engine
    params = GenerationParams(temperature=0.0, max_tokens=6, top_logprobs=5, stop=("\n",))
    samples = generator.generate(["The capital of France is", "Hello"], params).samples
    for sample in samples:
        assert len(sample.token_logprobs) == len(sample.top_logprobs) == len(sample.token_ids)
        for token, chosen, alternatives in zip(
            sample.token_ids, sample.token_logprobs, sample.top_logprobs, strict=True
        ):
            values = list(alternatives.values())
            assert len(alternatives) == 5 and values == sorted(values, reverse=True)
            assert next(iter(alternatives)) == token  # greedy: the most likely one
            assert chosen == pytest.approx(values[0]) and chosen <= 0


def test_prompt_scores_equal_the_generated_tokens_logprobs(engine: tuple) -> None:
    generator, scorer = engine
    params = GenerationParams(temperature=0.0, max_tokens=8, top_logprobs=2)
    prompt = generator.encode("1, 2, 3, 4,")
    (sample,) = generator.generate([prompt], params).samples
    ids = prompt + sample.token_ids
    chosen, with_alternatives = scorer.score([ids], 0)[0], scorer.score([ids], 2)[0]
    assert chosen.token_logprobs[0] is None and len(chosen.token_logprobs) == len(ids)
    assert chosen.token_logprobs[1:] == pytest.approx(
        with_alternatives.token_logprobs[1:], abs=1e-3
    )
    assert all(len(t) == 2 for t in with_alternatives.top_logprobs[1:] if t is not None)
    tail = chosen.token_logprobs[len(prompt) :]
    # int8 activations are quantized per forward, so a prefill and the decoding steps
    # round apart by a few hundredths of a nat.
    assert tail == pytest.approx(sample.token_logprobs, abs=0.25)
    assert sum(tail) == pytest.approx(sum(sample.token_logprobs), abs=0.5)


def test_scoring_one_token_prompts_and_a_right_continuation(engine: tuple) -> None:
    _, scorer = engine
    one, paris, banana = scorer.score(
        [
            [42],
            *(scorer.engine.encode("The capital of France is" + c) for c in (" Paris", " banana")),
        ]
    )
    assert one.token_logprobs == [None] and one.top_logprobs == [None]
    assert sum(paris.token_logprobs[1:]) > sum(banana.token_logprobs[1:]) + 2


def test_cancel_stops_between_steps_and_streams_see_each_step(engine: tuple) -> None:
    generator, _ = engine
    cancel = threading.Event()
    seen: list[int] = []

    def on_step(rows: list[Sample]) -> None:
        seen.append(sum(len(r.token_ids) for r in rows))
        if len(seen) == 3:
            cancel.set()

    params = GenerationParams(n=2, temperature=1.0, max_tokens=20, on_step=on_step)
    with pytest.raises(GenerationCancelled):
        generator.generate(["Once upon a time"], params, cancel)
    assert seen[:3] == [0, 2, 4] and len(seen) == 3
    with pytest.raises(GenerationCancelled):
        generator.generate(["Hi"], GREEDY, cancel)  # already cancelled: nothing runs


def test_a_prompt_past_the_context_is_refused(engine: tuple) -> None:
    generator, _ = engine
    with pytest.raises(PromptTooLong):
        generator.check_prompts(["x " * 9000], GREEDY)


def _copy_of_converted(tmp_path: Path) -> tuple[Path, Path]:
    checkpoint = cached_checkpoint(packaged_gguf(), LLMServerSettings().cache_dir)
    folder = converted_model(checkpoint, LLMServerSettings().cache_dir, "int8")
    copy = tmp_path / folder.name
    shutil.copytree(folder, copy)
    return checkpoint, copy


@pytest.mark.parametrize(
    ("damage", "reason"),
    [
        (lambda f: (f / "model.bin").write_bytes((f / "model.bin").read_bytes()[:1000]), "bytes"),
        (lambda f: (f / MANIFEST).unlink(), "manifest"),
        (lambda f: (f / "vocabulary.json").write_text("[]"), "vocabulary.json"),
    ],
)
def test_a_damaged_converted_model_is_a_clear_error(tmp_path: Path, damage, reason: str) -> None:
    checkpoint, copy = _copy_of_converted(tmp_path)
    damage(copy)
    with pytest.raises(ConvertedModelInvalid, match=reason) as caught:
        converted_model(checkpoint, tmp_path, "int8")
    assert str(copy) in str(caught.value) and "delete the folder" in str(caught.value)
