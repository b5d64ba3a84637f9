"""The scripted people show, through the real perception engine, the cues their situation
should produce: the generator and the engine check each other."""

from __future__ import annotations

from collections import Counter

import pytest

from services.persona.engine.perception import PerceptionEngine
from shared.models.persona import Observation
from sim.core.people.behaviours import BEHAVIOURS, StreamOptions, pose_stream


def _observations(name: str, seed: int) -> dict[int, list[Observation]]:
    engine = PerceptionEngine()
    seen: dict[int, list[Observation]] = {}
    for t, frame in pose_stream(name, seed):
        for reading in engine.update(t, "coco17", frame):
            seen.setdefault(reading.id, []).append(reading.observation)
    return seen


def _share(observations: list[Observation], **cues: object) -> float:
    hits = sum(all(getattr(o, k) == v for k, v in cues.items()) for o in observations)
    return hits / len(observations)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_each_situation_shows_its_cues(seed: int) -> None:
    wave = _observations("approach_and_wave", seed)[1]
    assert _share(wave[20:45], approach="approach", gaze="gaze") > 0.8
    assert _share(wave[-60:], hand_motion="waving", hands=1) > 0.8
    assert wave[-1].distance == "close"
    stare = _observations("stand_and_stare", seed)[1]
    assert _share(stare, gaze="gaze", distance="close", approach="static", hands=0) > 0.9
    assert _share(_observations("raise_one_hand", seed)[1][-60:], hands=1) > 0.9
    assert _share(_observations("raise_both_hands", seed)[1][-60:], hands=2) > 0.9
    past = _observations("walk_past", seed)[1]
    assert _share(past, hand_motion="not waving") > 0.9  # walking carries the hands along
    assert _share(past, gaze="no gaze") > 0.5  # looking where they walk
    away = _observations("leave", seed)[1]
    assert _share(away[15:], approach="leave", hand_motion="not waving") > 0.8


def test_a_group_takes_turns_waving() -> None:
    seen = _observations("group_of_3", seed=4)
    assert set(seen) == {1, 2, 3}
    waving = Counter(p for p, obs in seen.items() for o in obs if o.hand_motion == "waving")
    assert len(waving) >= 2  # more than one of them waved within the stream


def test_streams_are_seeded_noisy_and_drop_frames() -> None:
    options = StreamOptions(duration_s=2.0, drop=0.3)
    a = list(pose_stream("group_of_2", 9, options))
    b = list(pose_stream("group_of_2", 9, options))
    assert [(t, sorted(f)) for t, f in a] == [(t, sorted(f)) for t, f in b]
    assert any(len(frame) < 2 for _, frame in a)  # someone missing from some frames
    assert all(frame[p].shape == (17, 3) for _, frame in a for p in frame)
    with pytest.raises(KeyError, match="known"):
        next(pose_stream("dance", 0))
    assert len(BEHAVIOURS) == 9
