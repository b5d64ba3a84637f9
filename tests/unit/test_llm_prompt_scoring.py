"""Prompt scoring (`echo` with `logprobs`) on the real embedded model: a shared prefix
prefilled once or taken from the scorer's cache, the suffixes batched over it, gives the
same logprobs and alternatives as a plain forward of each prompt alone."""

import threading
from collections.abc import Iterator

import pytest
import torch

from services.llm.engine.generator import TextGenerator
from services.llm.engine.prompt_scoring import PromptScore, PromptScorer
from shared.llm_weights import cached_checkpoint, packaged_gguf
from shared.settings.llm import LLMServerSettings

pytestmark = pytest.mark.slow
SYSTEM = "You are a robot in a home. Be brief, kind and careful around people. " * 4


@pytest.fixture(scope="module")
def generator() -> Iterator[TextGenerator]:
    threads = torch.get_num_threads()
    torch.set_num_threads(2)
    checkpoint = cached_checkpoint(packaged_gguf(), LLMServerSettings().cache_dir)
    yield TextGenerator.from_checkpoint(checkpoint, dtype=torch.float32)
    torch.set_num_threads(threads)


def _check_against_plain_forward(gen: TextGenerator, score: PromptScore, top: int) -> None:
    ids = score.token_ids
    with torch.inference_mode():
        logprobs = gen.model(input_ids=torch.tensor([ids])).logits.float().log_softmax(-1)[0]
    assert score.token_logprobs[0] is None and score.top_logprobs[0] is None
    expected = logprobs[torch.arange(len(ids) - 1), torch.tensor(ids[1:])]
    assert score.token_logprobs[1:] == pytest.approx(expected.tolist(), abs=1e-4)
    for position, alternatives in enumerate(score.top_logprobs[1:]):
        assert alternatives is not None
        values, indices = logprobs[position].topk(top)
        assert list(alternatives) == indices.tolist()
        assert list(alternatives.values()) == pytest.approx(values.tolist(), abs=1e-4)


def test_batched_scores_equal_a_plain_forward_cached_or_not(generator: TextGenerator) -> None:
    scorer = PromptScorer(generator, tokens_per_forward=48)  # the prefix runs in chunks too
    first = [SYSTEM + "Alice waves. You" + c for c in (" wave back", " leave", " nod slowly")]
    # Shares the system prompt with the first request (a cache hit that parts from the
    # cached prefix), then the whole prefix again, then one prompt alone.
    later = [SYSTEM + "Bob sits. You" + c for c in (" sit", " bring tea")]
    for texts in (first, later, later, [first[1]]):
        encoded = [generator.encode(t) for t in texts]
        scores = scorer.score(encoded, top_logprobs=3)
        assert [s.token_ids for s in scores] == encoded
        for score in scores:
            _check_against_plain_forward(generator, score, 3)
    assert scorer.prefixes.hits == 3
    assert scorer.prefixes.reused_tokens > 3 * 60


def test_prompts_with_nothing_in_common_and_one_token_prompts(generator: TextGenerator) -> None:
    scorer = PromptScorer(generator, prefix_entries=0)
    encoded = [generator.encode(t) for t in ("Hello there", "A robot", "x")]
    scores = scorer.score(encoded, top_logprobs=0)
    assert scores[2].token_logprobs == [None] and scores[2].top_logprobs == [None]
    for score in scores[:2]:
        ids = score.token_ids
        with torch.inference_mode():
            logprobs = generator.model(input_ids=torch.tensor([ids])).logits.log_softmax(-1)[0]
        expected = [logprobs[i - 1, ids[i]].item() for i in range(1, len(ids))]
        assert score.token_logprobs[1:] == pytest.approx(expected, abs=1e-4)
        assert score.top_logprobs[1:] == [{}] * (len(ids) - 1)


def test_the_right_continuation_scores_higher(generator: TextGenerator) -> None:
    prefix = "The capital of France is"
    encoded = [generator.encode(prefix + c) for c in (" Paris", " banana")]
    paris, banana = PromptScorer(generator).score(encoded)
    start = len(generator.encode(prefix))

    def candidate(score: PromptScore) -> float:
        return sum(lp for lp in score.token_logprobs[start:] if lp is not None)

    assert candidate(paris) > candidate(banana) + 2


def test_scoring_waits_for_a_running_generation(generator: TextGenerator) -> None:
    scorer = PromptScorer(generator)
    done = threading.Event()

    def run() -> None:
        scorer.score([generator.encode("Hello there")])
        done.set()

    with generator.lock:  # as a generation holds it
        worker = threading.Thread(target=run)
        worker.start()
        assert not done.wait(0.3)
    worker.join(timeout=30)
    assert done.is_set()
