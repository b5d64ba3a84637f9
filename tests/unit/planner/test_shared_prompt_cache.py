"""Rows that continue one prompt read it from one copy (SharedPromptCache): attention equals
attention over the prompt copied into every row, with PyTorch's CPU kernel and without."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from services.planner.engine.model import kv_cache as model_module
from services.planner.engine.model.kv_cache import LayerCache, SharedPromptCache


def _case(heads: int, kv_heads: int, length: int) -> tuple[torch.Tensor, ...]:
    torch.manual_seed(0)
    prompts, group, dim = 3, 4, 8
    lengths = [7, 5, 9]
    rows = [
        LayerCache(torch.randn(1, kv_heads, n, dim), torch.randn(1, kv_heads, n, dim), n)
        for n in lengths
    ]
    shared = SharedPromptCache.start(rows, group)
    own_k = torch.randn(prompts * group, kv_heads, 2 + length, dim)
    own_v = torch.randn(prompts * group, kv_heads, 2 + length, dim)
    shared = shared.extend(own_k[:, :, :2], own_v[:, :, :2]).extend(
        own_k[:, :, 2:], own_v[:, :, 2:]
    )
    q = torch.randn(prompts * group, heads, length, dim)
    # each row's own keys: the first hidden in row 0 (padding), causal among the new ones
    own_mask = torch.ones(prompts * group, 1, length, 2 + length, dtype=torch.bool)
    own_mask[..., 2:] = torch.ones(length, length, dtype=torch.bool).tril()
    own_mask[0, ..., 0] = False
    # the same attention over copies: each row's prompt right-aligned, then its own keys
    width = max(lengths)
    keys = torch.zeros(prompts * group, kv_heads, width + 2 + length, dim)
    values = torch.zeros_like(keys)
    keep = torch.zeros(prompts * group, 1, length, width + 2 + length, dtype=torch.bool)
    for r in range(prompts * group):
        p, n = r // group, lengths[r // group]
        keys[r, :, width - n : width] = rows[p].keys[0]
        values[r, :, width - n : width] = rows[p].values[0]
        keep[r, ..., width - n : width] = True
    keys[:, :, width:], values[:, :, width:] = own_k, own_v
    keep[..., width:] = own_mask
    expected = F.scaled_dot_product_attention(
        q, keys, values, attn_mask=keep, enable_gqa=heads != kv_heads
    )
    return shared.attend(q, own_mask), expected


@pytest.mark.parametrize("kernel", ["pytorch", "plain"])
@pytest.mark.parametrize(("heads", "kv_heads", "length"), [(4, 4, 1), (4, 2, 3)])
def test_attention_over_a_shared_prompt_equals_attention_over_copies(
    monkeypatch: pytest.MonkeyPatch, kernel: str, heads: int, kv_heads: int, length: int
) -> None:
    if kernel == "plain":
        monkeypatch.setattr(model_module, "_FLASH_WITH_LSE", None)
    got, expected = _case(heads, kv_heads, length)
    assert torch.allclose(got, expected, atol=1e-5)


def test_rows_only_move_within_their_group() -> None:
    rows = [LayerCache(torch.randn(1, 2, 3, 4), torch.randn(1, 2, 3, 4), 3) for _ in range(2)]
    shared = SharedPromptCache.start(rows, 2)
    assert shared.select(torch.tensor([1, 1, 3, 2])).own.keys.shape[0] == 4
    with pytest.raises(ValueError, match="within their group"):
        shared.select(torch.tensor([2, 1, 2, 3]))
