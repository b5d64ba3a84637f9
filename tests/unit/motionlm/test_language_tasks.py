"""MotionLanguageEngine's tasks on the tiny random LM and a stand-in codec (codes from the
features' frame means, features from the codes): shapes, lengths, persons in their slots,
captions before edits, motions resolved in chats, token counts, refusals."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
import torch

from services.motionlm.engine.language.generation import Sampling
from services.motionlm.engine.language.motion_grammar import GenerationBudgetExceeded
from services.motionlm.engine.tasks import ChatTurn, GenerationOptions, MotionLanguageEngine
from shared.domain_errors import InvalidInput
from tests.unit.motionlm.tiny_language import D, K, one_thread, tiny_language_model

__all__ = ["one_thread"]  # autouse: every test here runs on one thread
F = 262


class StandInCodec:
    """Encodes each 4-frame window of a person to D copies of one code; decodes a code to
    4 frames filled with its value."""

    config = SimpleNamespace(codebook_size=K, depth=D, downsample=4)

    def encode_pair(self, motion: Any) -> torch.Tensor:
        x = torch.as_tensor(np.asarray(motion)).transpose(0, 1)  # (P, T, F)
        missing = -x.shape[1] % 4
        x = torch.cat([x, x[:, -1:].expand(-1, missing, -1)], 1) if missing else x
        means = x.reshape(x.shape[0], -1, 4, F).mean((2, 3))
        codes = (means.abs() * 10).long() % K
        return codes[..., None].expand(-1, -1, D).clone()

    def decode_pair(self, codes: Any) -> torch.Tensor:
        k = torch.as_tensor(np.asarray(codes)).float()[..., 0]  # (P, L)
        return k.repeat_interleave(4, 1)[..., None].expand(-1, -1, F).transpose(0, 1).clone()


@pytest.fixture(scope="module")
def engine() -> MotionLanguageEngine:
    return MotionLanguageEngine(
        StandInCodec(), tiny_language_model(seed=2), min_steps=2, max_steps=12
    )


OPTIONS = GenerationOptions(sampling=Sampling(temperature=1.0, seed=0), max_new_tokens=120)
UNCAPPED = GenerationOptions(sampling=Sampling(temperature=1.0, seed=0))


def _motion(frames: int, persons: int = 2, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(frames, persons, F)).astype(np.float32)


def test_text_to_motion_honours_the_duration(engine: MotionLanguageEngine) -> None:
    result = engine.text_to_motion("two people hug", duration_s=1.2, options=OPTIONS)
    assert result.motion.shape == (36, 2, F)  # 1.2 s at 30 fps: 9 steps of 4 frames
    assert result.tokens.motion == result.tokens.generated == 9 * 2 * (D + 2) + 1
    assert result.tokens.prompt > 0 and result.timings.total_s >= result.timings.generate_s
    free = engine.text_to_motion("two people hug", options=OPTIONS)
    assert 2 * 4 <= len(free.motion) <= 12 * 4
    with pytest.raises(InvalidInput):
        engine.text_to_motion("too long", duration_s=60.0)


def test_motion_to_text_and_reasoning_answer_in_text(engine: MotionLanguageEngine) -> None:
    caption = engine.motion_to_text(_motion(20), options=OPTIONS)
    assert isinstance(caption.text, str) and caption.motions == () and caption.tokens.motion == 0
    answer = engine.reason(
        "What happens next?",
        _motion(16),
        history=[ChatTurn("user", "Look: <motion:m1>"), ChatTurn("assistant", "A wave.")],
        motions={"m1": _motion(8)},
        options=OPTIONS,
    )
    assert isinstance(answer.text, str) and answer.tokens.prompt > 0
    with pytest.raises(InvalidInput, match="unknown motion"):
        engine.reason("?", None, history=[ChatTurn("user", "<motion:nope>")])
    with pytest.raises(InvalidInput):
        engine.motion_to_text(_motion(20, persons=1))


def test_react_keeps_the_actor_in_its_slot(engine: MotionLanguageEngine) -> None:
    actor = _motion(18, persons=1)[:, 0]
    for slot, index in (("a", 0), ("b", 1)):
        result = engine.react(actor, slot, caption="a handshake", options=OPTIONS)  # type: ignore[arg-type]
        assert result.motion.shape == (18, 2, F)
        assert np.array_equal(result.motion[:, index], actor)


def test_predict_returns_the_prefix_and_three_times_as_much(engine: MotionLanguageEngine) -> None:
    prefix = _motion(12)  # 3 steps given, 9 predicted
    result = engine.predict(prefix, options=OPTIONS)
    assert result.motion.shape == (12 + 36, 2, F)
    assert np.array_equal(result.motion[:12], prefix)


def test_edit_writes_the_caption_first_then_the_motion(engine: MotionLanguageEngine) -> None:
    seen: list[bool] = []
    options = GenerationOptions(
        sampling=Sampling(seed=1), max_new_tokens=60, on_token=lambda e: seen.append(e.in_motion)
    )
    result = engine.edit(_motion(16), "Make one person shy.", options=options)
    assert result.caption == result.text and result.motion.shape[1:] == (2, F)
    assert 2 * 4 <= len(result.motion) <= 8 * 4  # between half and twice the 4 given steps
    first_motion = seen.index(True)
    assert not any(seen[:first_motion]) and all(seen[first_motion:])  # caption, then motion


def test_an_edit_leaves_room_for_its_motion_however_long_the_caption(
    engine: MotionLanguageEngine, monkeypatch: pytest.MonkeyPatch
) -> None:
    stops = torch.tensor(list(engine.format.stop_ids))

    def never_stop(module: Any, inputs: Any, logits: torch.Tensor) -> torch.Tensor:
        return logits.index_fill(-1, stops, float("-inf"))

    monkeypatch.setattr(engine.generator, "context", 400)
    hook = engine.lm.model.lm_head.register_forward_hook(never_stop)
    try:  # the caption runs until its cap; the edited motion must still fit after it
        result = engine.edit(_motion(16), "Make one person shy.", options=UNCAPPED)
        [batched] = engine.edit_batch([_motion(16)], ["Make one person shy."], None, UNCAPPED)
    finally:
        hook.remove()
    for edited in (result, batched):
        assert edited.caption and edited.motion.shape[1:] == (2, F)
        assert edited.tokens.prompt + edited.tokens.generated > 400  # two prompts, one cap each
    monkeypatch.setattr(engine.generator, "context", 60)
    with pytest.raises(InvalidInput) as refused:
        engine.edit(_motion(16), "Make one person shy.", options=UNCAPPED)
    assert refused.value.field == "command"


def test_chat_resolves_motions_and_returns_generated_ones(engine: MotionLanguageEngine) -> None:
    start = int(engine.vocab.motion_start)

    def favour_motions(module: Any, inputs: Any, logits: torch.Tensor) -> torch.Tensor:
        return logits.index_add(-1, torch.tensor([start]), torch.full((*logits.shape[:-1], 1), 8.0))

    hook = engine.lm.model.lm_head.register_forward_hook(favour_motions)
    try:
        history = [ChatTurn("user", "Show me something like <motion:x>")]
        result = engine.chat(history, {"x": _motion(8)}, OPTIONS)
    finally:
        hook.remove()
    assert len(result.motions) >= 1 and "<motion:0>" in result.text
    assert all(m.shape[1:] == (2, F) for m in result.motions)
    with pytest.raises(InvalidInput):
        engine.chat([ChatTurn("assistant", "hi")])


def test_add_person_and_groups(engine: MotionLanguageEngine) -> None:
    pair = _motion(16)
    result = engine.add_person(pair, "a third friend joins", options=OPTIONS)
    assert result.motion.shape == (16, 3, F) and np.array_equal(result.motion[:, :2], pair)
    group = engine.group("friends chat", 4, duration_s=0.8, options=OPTIONS)
    assert group.motion.shape == (24, 4, F) and group.tokens.generated > result.tokens.generated
    with pytest.raises(InvalidInput):
        engine.add_person(pair, "x", anchor=2)


def test_a_tight_budget_refuses(engine: MotionLanguageEngine) -> None:
    with pytest.raises(GenerationBudgetExceeded):
        engine.text_to_motion("x", duration_s=1.2, options=GenerationOptions(max_new_tokens=20))
    info = engine.info()
    assert info["codebook_size"] == K and info["depth"] == D and info["prompt_format"] == "chat"
    assert engine.count_motion_tokens(16, 2) == 4 * 2 * (D + 2) + 2
