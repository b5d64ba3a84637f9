"""Runs of the CLARA evaluation side by side (pipelines/clara_eval/compare.py): only the
commands every run has, each run's interval, and the paired difference from the first."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pipelines.clara_eval.compare import comparison, load_records, main

LABELS = ["clear", "ambiguous", "infeasible"]


def _record(index: int, predicted: str, sigma: float) -> dict[str, Any]:
    label = LABELS[index % 3]
    decision = {"label": predicted, "question": None, "explanation": None}
    scores = {
        k: sigma
        for k in (
            "clara_sigma",
            "clara_sigma_grounded",
            "entropy",
            "normalised_entropy",
            "semantic_entropy",
            "lexical_similarity",
            "clara_sigma_no_context_sampling",
        )
    }
    return {
        "index": str(index),
        "robot": "cooking",
        "label": label,
        "goal": "g",
        "clara": decision,
        "clara_grounded": decision,
        "inner_monologue": {"label": "clear"},
        "clam": {"label": "clear"},
        "scores": scores,
    }


def _write(path: Path, rows: list[dict[str, Any]]) -> Path:
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


def test_a_perfect_run_beats_a_blind_one_on_the_shared_commands(tmp_path: Path) -> None:
    blind = [_record(i, "clear", 0.5) for i in range(60)]
    perfect = [_record(i, LABELS[i % 3], 0.0 if i % 3 == 0 else 1.0) for i in range(30)]
    text = comparison(
        {
            "blind": load_records(_write(tmp_path / "a.jsonl", blind)),
            "perfect": load_records(_write(tmp_path / "b.jsonl", perfect)),
        }
    )
    assert text.startswith("30 commands shared by every run (10 clear, 10 ambiguous")
    row = next(line for line in text.splitlines() if line.startswith("| CLARA (paper) |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1].startswith("0.333")
    assert cells[2].startswith("1.000")
    assert cells[3].startswith("+0.667")
    auroc = next(line for line in text.splitlines() if line.startswith("| Entropy |"))
    assert "| 0.500 [" in auroc and "| 1.000 [" in auroc


def test_runs_that_share_nothing_are_refused(tmp_path: Path) -> None:
    a = _write(tmp_path / "a.jsonl", [_record(1, "clear", 0.1)])
    b = _write(tmp_path / "b.jsonl", [_record(2, "clear", 0.1)])
    try:
        main([f"a={a}", f"b={b}"])
    except SystemExit as stop:
        assert stop.code == 2
    else:
        raise AssertionError("expected a usage error")
