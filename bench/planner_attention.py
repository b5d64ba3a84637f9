"""One attention layer of the planner's decoding, side by side: rows that continue one prompt
reading it from one shared copy (`SharedPromptCache.attend`) against the same attention over
the prompt copied into every row (SDPA), at the shapes a K = 4 search has (B = 3 prompts).

    .venv/bin/python bench/planner_attention.py [--threads 2] [--repeats 300]

The beam search uses the shared form (width 8 rows per prompt); the world model's steps and
the prefills copy prompts, where this bench shows the shared form is no faster.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import torch
import torch.nn.functional as F
from _processes import LOG_DIR  # noqa: F401  (puts the repository on sys.path)

from services.planner.engine.model import LayerCache, SharedPromptCache

HEADS, DIM = 4, 32  # the embedded backbone: d_model 128, 4 heads
SHAPES = {  # name: (prompts, rows per prompt, prompt positions, own positions, queries)
    "beam step (3 x 8 beams)": (3, 8, 380, 10, 1),
    "world-model step (3 x 4 children)": (3, 4, 400, 40, 1),
    "drafted world-model step (7 tokens)": (3, 4, 400, 60, 7),
    "node-query prefill (12 on one base)": (1, 12, 130, 150, 150),
}


def _time(call: Callable[[], object], repeats: int) -> float:
    call()
    started = time.perf_counter()
    for _ in range(repeats):
        call()
    return (time.perf_counter() - started) / repeats * 1e6


def _compare(name: str, shape: tuple[int, int, int, int, int], repeats: int) -> None:
    prompts, group, n_prompt, n_own, queries = shape
    rows = prompts * group

    def tensor(n: int, positions: int) -> torch.Tensor:
        return torch.randn(n, HEADS, positions, DIM)

    kept = [LayerCache(tensor(1, n_prompt), tensor(1, n_prompt), n_prompt) for _ in range(prompts)]
    own_k, own_v = tensor(rows, n_own), tensor(rows, n_own)
    shared = SharedPromptCache.start(kept, group).extend(own_k, own_v)
    q = tensor(rows, queries)
    own_mask = torch.ones(rows, 1, queries, n_own, dtype=torch.bool).tril(n_own - queries)
    keys = torch.cat([torch.cat([r.keys for r in kept]).repeat_interleave(group, 0), own_k], 2)
    values = torch.cat([torch.cat([r.values for r in kept]).repeat_interleave(group, 0), own_v], 2)
    mask = torch.cat([torch.ones(rows, 1, queries, n_prompt, dtype=torch.bool), own_mask], -1)

    def copied() -> torch.Tensor:
        return F.scaled_dot_product_attention(q, keys, values, attn_mask=mask)

    def one_copy() -> torch.Tensor:
        return shared.attend(q, own_mask)

    if not torch.allclose(one_copy(), copied(), atol=1e-4):
        raise SystemExit(f"{name}: the shared attention differs from the copied one")
    runs = [(_time(one_copy, repeats), _time(copied, repeats)) for _ in range(3)]  # interleaved
    a, b = sorted(r[0] for r in runs)[1], sorted(r[1] for r in runs)[1]  # medians
    print(f"  {name:<38}{a:>10.0f}{b:>10.0f}{b / a:>7.2f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=300)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    print(f"one attention layer, {HEADS} heads of {DIM}, {args.threads} threads (us per call)")
    print(f"  {'shape':<38}{'shared':>10}{'copied':>10}{'ratio':>8}")
    for name, shape in SHAPES.items():
        _compare(name, shape, args.repeats)


if __name__ == "__main__":
    main()
