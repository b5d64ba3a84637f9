"""The adapted planner's training step (pipelines/clara_planner/train.py) on a tiny random
Llama: the loss with the prompt run for its cache only is the continuation's loss of one
full forward pass, and only the continuation is scored."""

from __future__ import annotations

import pytest
import torch

from pipelines.clara_planner.train import Encoded, corpus_digest, loss_on, split_tensors
from tests.support.tiny_llama import tiny_llama

transformers = pytest.importorskip("transformers")


def _tiny_llama() -> torch.nn.Module:
    model: torch.nn.Module = tiny_llama()
    return model.eval()


ROW = Encoded(input_ids=[5, 9, 11, 3, 7, 20, 21, 22], labels=[-100] * 5 + [20, 21, 22])


def test_the_split_ends_the_context_one_token_before_the_continuation() -> None:
    context, tail, labels = split_tensors(ROW)
    assert context.tolist() == [[5, 9, 11, 3]]
    assert tail.tolist() == [[7, 20, 21, 22]]
    assert labels.tolist() == [[-100, 20, 21, 22]]


def test_the_cached_prompt_loss_equals_one_full_forward_pass() -> None:
    model = _tiny_llama()
    split = float(loss_on(model, ROW, torch.float32).detach())
    with torch.no_grad():
        full = model(input_ids=torch.tensor([ROW.input_ids]), labels=torch.tensor([ROW.labels]))
    assert split == pytest.approx(float(full.loss), rel=1e-5)


def test_gradients_reach_the_weights_through_the_continuation_only() -> None:
    model = _tiny_llama().train()
    loss_on(model, ROW, torch.float32).backward()
    embedding = model.get_input_embeddings().weight.grad
    assert embedding is not None
    # Prompt-only tokens (5, 9, 11, 3) get no gradient through their embeddings.
    assert all(float(embedding[t].abs().sum()) == 0.0 for t in (5, 9, 11, 3))
    assert float(embedding[7].abs().sum()) > 0.0


def test_the_corpus_digest_changes_with_any_row_or_their_order() -> None:
    other = Encoded(input_ids=[5, 9, 1], labels=[-100, -100, 1])
    assert corpus_digest([ROW, other]) == corpus_digest([ROW, other])
    assert corpus_digest([ROW, other]) != corpus_digest([other, ROW])
    changed = Encoded(input_ids=[5, 9, 2], labels=[-100, -100, 2])
    assert corpus_digest([ROW, other]) != corpus_digest([ROW, changed])
