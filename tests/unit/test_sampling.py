import torch

from services.llm.engine.sampling import NUCLEUS_CANDIDATES, request_generator, sample_next


def _logprobs(rows: int, vocab: int, sharp: float) -> torch.Tensor:
    return (
        torch.randn(rows, vocab, generator=torch.Generator().manual_seed(0)) * sharp
    ).log_softmax(-1)


def test_greedy_is_argmax() -> None:
    lp = _logprobs(4, 100, 3.0)
    assert torch.equal(sample_next(lp, 0.0, 1.0, request_generator(1)), lp.argmax(-1))


def test_same_seed_same_draws_and_different_seeds_differ() -> None:
    lp = _logprobs(8, 1000, 1.0)
    a = sample_next(lp, 1.0, 1.0, request_generator(5))
    b = sample_next(lp, 1.0, 1.0, request_generator(5))
    c = torch.stack([sample_next(lp, 1.0, 1.0, request_generator(s)) for s in range(20)])
    assert torch.equal(a, b)
    assert len({tuple(row.tolist()) for row in c}) > 1


def _empirical(lp: torch.Tensor, top_p: float, draws: int) -> torch.Tensor:
    rng = request_generator(3)
    counts = torch.zeros(lp.shape[-1])
    for _ in range(draws):
        counts[sample_next(lp, 1.0, top_p, rng)] += 1
    return counts / draws


def test_inverse_cdf_matches_the_distribution() -> None:
    lp = torch.tensor([[0.5, 0.3, 0.2]]).log()
    freq = _empirical(lp, 1.0, 4000)
    assert torch.allclose(freq, torch.tensor([0.5, 0.3, 0.2]), atol=0.03)


def test_nucleus_keeps_exactly_the_smallest_prefix_reaching_top_p() -> None:
    lp = torch.tensor([[0.5, 0.3, 0.15, 0.05]]).log()
    freq = _empirical(lp, 0.7, 3000)  # prefix {0.5, 0.3} reaches 0.7
    assert freq[2] == 0 and freq[3] == 0
    assert abs(freq[0] - 0.5 / 0.8) < 0.04


def test_flat_distributions_fall_back_to_the_full_sort() -> None:
    vocab = NUCLEUS_CANDIDATES * 4
    lp = torch.full((2, vocab), -torch.log(torch.tensor(float(vocab))))
    drawn = torch.stack([sample_next(lp, 1.0, 0.9, request_generator(s)) for s in range(50)])
    # With a uniform distribution the nucleus spans 90% of the vocabulary, far beyond the
    # candidate prefix: draws must land outside it too.
    assert (drawn >= NUCLEUS_CANDIDATES).any()
