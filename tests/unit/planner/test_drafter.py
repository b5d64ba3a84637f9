"""The world model's drafter: an n-gram table of the training split's edges and deltas."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from services.planner.engine.data.dataset import read_transitions, split_episodes
from services.planner.engine.model.drafter import NgramDrafter, build_drafter
from services.planner.engine.text.scene_delta import scene_delta
from services.planner.engine.text.tokenizer import PlannerTokenizer
from tests.unit.planner import synthetic

EOS = 0


def test_the_longest_known_context_decides_and_ties_go_to_the_smaller_token() -> None:
    drafter = NgramDrafter.build([[1, 2, 3, 4, EOS], [9, 2, 3, 5, EOS], [7, 3, 6, EOS]], [EOS])
    # after "3": 4, 5 and 6 once each (the smallest wins); after "2 3": 4 and 5; after
    # "1 2 3" only 4, after "9 2 3" only 5
    assert drafter.draft([3], 1) == [4]
    assert drafter.draft([1, 2, 3], 3) == [4, EOS]  # a stop token ends the draft
    assert drafter.draft([9, 2, 3], 3) == [5, EOS]
    assert drafter.draft([8], 4) == []  # a context never seen: no draft
    assert drafter.draft([1, 2, 3], 0) == []


def test_a_draft_stops_at_its_limit() -> None:
    drafter = NgramDrafter.build([[1, 1, 1, 1, 1, 1, 1, 1]], [EOS], order=2)
    assert drafter.draft([1], 5) == [1] * 5


def test_the_table_round_trips_through_json_and_rejects_other_files() -> None:
    drafter = NgramDrafter.build([[1, 2, 3, 4, EOS], [2, 3, 5, EOS]], [EOS])
    again = NgramDrafter.from_json(json.loads(json.dumps(drafter.to_json())))
    assert (again.order, again.table, again.stops) == (drafter.order, drafter.table, drafter.stops)
    with pytest.raises(ValueError, match="not a drafter"):
        NgramDrafter.from_json({"format": "something else"})
    with pytest.raises(ValueError, match="order"):
        NgramDrafter(0, {}, [])


def test_a_split_drafts_its_own_deltas(tmp_path: Path) -> None:
    path = synthetic.write(tmp_path / "sys2.jsonl", 6)
    transitions = read_transitions(path)
    train, _ = split_episodes(transitions, 0.0, 0)
    tok = PlannerTokenizer.from_sys2_rows(synthetic.rows(6))
    drafter = build_drafter(train, tok)
    first = train[0]
    context = [*tok.encode(first.edge), tok.node_id]
    delta = [*tok.encode(scene_delta(first.node, first.next_node)), tok.eos_id]
    drafted = drafter.draft(context, len(delta))
    assert drafted[:3] == delta[:3]  # the synthetic deltas repeat: the table knows them
