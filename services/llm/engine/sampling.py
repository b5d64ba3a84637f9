"""Token sampling: temperature and nucleus (top-p) on log-probabilities, with a per-request
`torch.Generator` so a `seed` reproduces a request even while other requests run.

Sampling is by inverse CDF (one uniform number per row and a binary search) rather than
`torch.multinomial` or Gumbel noise over the 49k-token vocabulary: drawing a random number
per vocabulary entry costs ~11 ms per step for 10 rows on 2 cores, more than the model's
own batched forward. The nucleus is looked for among the top 1024 tokens first, row by
row, and a larger sort is done only for rows whose prefix holds less than `top_p` of the
mass, so the result is exact either way.
"""

from __future__ import annotations

import torch

CANDIDATE_LADDER = (1024, 8192)
NUCLEUS_CANDIDATES = CANDIDATE_LADDER[0]


def _inverse_cdf(probs: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    cdf = probs.cumsum(dim=-1)
    u = torch.rand((probs.shape[0], 1), generator=generator, dtype=cdf.dtype) * cdf[:, -1:]
    return torch.searchsorted(cdf, u).squeeze(1).clamp(max=probs.shape[-1] - 1)


def _nucleus(probs_sorted: torch.Tensor, top_p: float) -> torch.Tensor:
    # Keep the smallest prefix whose mass reaches top_p (the first token always stays).
    outside = probs_sorted.cumsum(dim=-1) - probs_sorted > top_p
    return probs_sorted.masked_fill(outside, 0.0)


def _nucleus_sample(probs: torch.Tensor, top_p: float, generator: torch.Generator) -> torch.Tensor:
    """Per row, look for the nucleus among the top 1024 tokens, then 8192, then all: most
    rows are done at the first, cheap step and only the rest pay for a larger sort."""
    picked = torch.empty(probs.shape[0], dtype=torch.long)
    pending = torch.arange(probs.shape[0])
    vocab = probs.shape[-1]
    for k in (*[c for c in CANDIDATE_LADDER if c < vocab], vocab):
        top_probs, top_ids = probs[pending].topk(k, dim=-1)
        done = top_probs.sum(dim=-1) >= top_p if k < vocab else torch.ones_like(pending).bool()
        if bool(done.any()):
            choice = _inverse_cdf(_nucleus(top_probs[done], top_p), generator)
            picked[pending[done]] = top_ids[done].gather(1, choice[:, None]).squeeze(1)
        pending = pending[~done]
        if pending.numel() == 0:
            break
    return picked


def sample_next(
    logprobs: torch.Tensor, temperature: float, top_p: float, generator: torch.Generator
) -> torch.Tensor:
    """Draw one token per row from `logprobs` (B, V), float32. Returns (B,) token ids."""
    if temperature == 0.0:
        return logprobs.argmax(dim=-1)
    probs = torch.softmax(logprobs / temperature, dim=-1)
    if top_p >= 1.0:
        return _inverse_cdf(probs, generator)
    return _nucleus_sample(probs, top_p, generator)


def request_generator(seed: int | None) -> torch.Generator:
    generator = torch.Generator()
    if seed is None:
        generator.seed()
    else:
        generator.manual_seed(seed % (2**63))
    return generator
