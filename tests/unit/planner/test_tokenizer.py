"""The planner tokenizer: lossless, deterministic, saved as JSON."""

from __future__ import annotations

import json
from pathlib import Path

from services.planner.engine.text.tokenizer import SPECIAL_TOKENS, PlannerTokenizer, pieces
from tests.unit.planner import synthetic


def _tokenizer() -> PlannerTokenizer:
    return PlannerTokenizer.from_sys2_rows(synthetic.rows(4))


def test_pieces_join_back_to_any_text() -> None:
    for text in [synthetic.START, "  two  spaces\t\ttab\n\n", "grasp(é x)", ""]:
        assert "".join(pieces(text)) == text


def test_round_trip_of_scene_graphs_and_edges() -> None:
    tok = _tokenizer()
    for row in synthetic.rows(4):
        for field in ("instruction", "node", "next_node", "edge"):
            assert tok.decode(tok.encode(row[field])) == row[field]
    # numbers stay whole tokens: "(10, 10)" is "(", "10", ",", " 10", ")"
    assert tok.encode("(10, 10)") == [tok.ids[p] for p in ["(", "10", ",", " 10", ")"]]


def test_unseen_words_fall_back_to_characters_and_unknown_characters_to_unk() -> None:
    tok = _tokenizer()
    assert " green" not in tok.ids
    assert tok.decode(tok.encode("a green block")) == "a green block"
    ids = tok.encode("block \u2603")
    assert tok.unk_id in ids


def test_special_tokens_come_first_and_are_skipped_when_decoding() -> None:
    tok = _tokenizer()
    assert tok.vocabulary[: len(SPECIAL_TOKENS)] == list(SPECIAL_TOKENS)
    ids = [tok.bos_id, *tok.encode("bowl"), tok.edge_id, tok.eos_id]
    assert tok.decode(ids) == "bowl"
    assert tok.decode(ids, skip_special=False) == "<bos>bowl<edge><eos>"
    assert "<done>" == tok.decode(tok.encode("<done>"))


def test_vocabulary_does_not_depend_on_row_order(tmp_path: Path) -> None:
    rows = synthetic.rows(6)
    assert PlannerTokenizer.from_sys2_rows(rows).vocabulary == (
        PlannerTokenizer.from_sys2_rows(rows[::-1]).vocabulary
    )
    path = synthetic.write(tmp_path / "sys2.jsonl", 6)
    assert PlannerTokenizer.from_sys2_file(path).vocabulary == (
        PlannerTokenizer.from_sys2_rows(rows).vocabulary
    )


def test_saved_as_json_and_loaded_back(tmp_path: Path) -> None:
    tok = _tokenizer()
    tok.save(tmp_path / "tokenizer.json")
    data = json.loads((tmp_path / "tokenizer.json").read_text())
    assert data["format"].startswith("vine-planner-tokenizer")
    loaded = PlannerTokenizer.load(tmp_path / "tokenizer.json")
    assert loaded.vocabulary == tok.vocabulary
    assert loaded.encode(synthetic.START) == tok.encode(synthetic.START)
