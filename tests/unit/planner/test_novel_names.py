"""Names the planner never saw: placeholders in, names back out (novel_names.py), and name
dropout in training, which is what lets a trained planner write them."""

from __future__ import annotations

import json
import random
from dataclasses import replace
from pathlib import Path

import pytest

from services.planner.engine.checkpoint import load_checkpoint
from services.planner.engine.data.dataset import transitions_from_rows
from services.planner.engine.data.novel_names import (
    PLACEHOLDERS,
    NameAliases,
    NameDropout,
    name_words,
    replace_names,
    vocabulary_knows,
)
from services.planner.engine.search.search_tree import SearchResult
from services.planner.engine.search.tree_search import SearchParams, search
from services.planner.engine.text.scene_delta import canonical
from services.planner.engine.text.tokenizer import PlannerTokenizer, pieces
from services.planner.engine.training.training import EpochItems, TrainingConfig, train_planner
from tests.unit.planner import synthetic

INSTRUCTION = "put the block in the bowl"
COLOURS = ("red", "green", "yellow")


def start(colour: str) -> str:
    return canonical(
        f"gripper open at (10, 10)\n{colour} block at (20, 30) box [15 25 25 35]\nbowl at (60, 30)"
    )


def holding(colour: str) -> str:
    return canonical(
        f"gripper closed at (20, 12)\n{colour} block at (20, 12) box [15 7 25 17]\n"
        f"bowl at (60, 30)\ngripper grasped {colour} block"
    )


def placed(colour: str) -> str:
    return canonical(
        f"gripper open at (60, 20)\n{colour} block at (60, 30) box [55 25 65 35]\n"
        f"bowl at (60, 30)\n{colour} block inside bowl"
    )


def rows(episodes: int) -> list[dict[str, object]]:
    """One block of a colour that changes between episodes, always put in the bowl."""
    out: list[dict[str, object]] = []
    for i in range(episodes):
        c = COLOURS[i % len(COLOURS)]
        nodes, edges = [start(c), holding(c), placed(c)], [f"grasp({c} block)"]
        edges.append(f"place({c} block, bowl)")
        out += [
            {
                "episode": i,
                "step": k,
                "task": "blocks",
                "split": "seen",
                "instruction": INSTRUCTION,
                "history": edges[:k],
                "node": nodes[k],
                "edge": edges[k],
                "next_node": nodes[k + 1],
                "terminal": k == 1,
                "outcome": "success" if k == 1 else "running",
                "episode_outcome": "success",
            }
            for k in range(2)
        ]
    return out


def knows(word: str) -> bool:
    return word in {"gripper", "red", "block", "bowl"}


def test_unknown_name_words_get_placeholders_in_sorted_order() -> None:
    scene = "gripper open at (1, 2)\npurple block at (3, 4)\namber cup at (5, 6)"
    aliases = NameAliases.for_texts([scene], knows)
    assert aliases.pairs == (("amber", "novel_a"), ("cup", "novel_b"), ("purple", "novel_c"))
    # a placeholder already used as a word in the texts is skipped
    taken = NameAliases.for_texts([scene + "\nnovel_a on table"], knows)
    assert [p for _, p in taken.pairs] == ["novel_b", "novel_c", "novel_d"]
    # words of relations and of the instruction are not names
    assert not NameAliases.for_texts(["red block at (1, 2)\nred block on table"], knows)


@pytest.mark.parametrize(
    ("word", "text", "hidden"),
    [
        (  # whole words only
            "can",
            "put the spam can in the drawer; scan the cane\ngrasp(can)",
            "put the spam novel_a in the drawer; scan the cane\ngrasp(novel_a)",
        ),
        (  # a name `box`, but not the bounding-box marker
            "box",
            "box at (139, 98) box [123 86 155 110]\nspam can left of box",
            "novel_a at (139, 98) box [123 86 155 110]\nspam can left of novel_a",
        ),
    ],
)
def test_hide_and_restore_are_inverse_on_whole_name_words(
    word: str, text: str, hidden: str
) -> None:
    aliases = NameAliases(((word, "novel_a"),))
    assert aliases.hide(text) == hidden
    assert aliases.restore(hidden) == text


def test_hidden_and_restored_scenes_are_in_canonical_order() -> None:
    scene = canonical("gripper open at (1, 2)\nbottle at (3, 4)\nmug at (5, 6)")
    aliases = NameAliases((("bottle", "novel_a"),))
    hidden = aliases.hide_scene(scene)
    assert hidden.splitlines()[1:] == ["mug at (5, 6)", "novel_a at (3, 4)"]
    assert aliases.restore_scene(hidden) == scene


def test_the_tokenizer_holds_the_placeholders_in_both_positions() -> None:
    tok = PlannerTokenizer.from_sys2_rows(synthetic.rows(2))
    for placeholder in PLACEHOLDERS:
        for form in (placeholder, f" {placeholder}"):
            assert pieces(form) == [form] and form in tok.ids
    check = vocabulary_knows(tok.vocabulary)
    assert check is not None and check("block") and not check("purple")
    # a vocabulary from before the placeholders: names are left alone
    old = [t for t in tok.vocabulary if "novel_" not in t]
    assert vocabulary_knows(old) is None


def test_dropout_takes_the_words_that_vary_between_training_scenes() -> None:
    dropout = NameDropout.from_scenes([start(c) for c in COLOURS], 0.5)
    assert dropout.words == {"red", "green", "yellow"}  # not gripper, block or bowl
    assert name_words(start("red")) == {"gripper", "red", "block", "bowl"}
    assert not NameDropout.from_scenes([start("red")] * 3, 0.5).words
    assert not NameDropout.from_scenes([start(c) for c in COLOURS], 0.0).words
    draws = [dropout.draw(start("red"), random.Random(i)) for i in range(200)]
    share = sum(bool(d) for d in draws) / len(draws)
    assert 0.35 < share < 0.65
    assert {d.pairs for d in draws if d} == {(("red", "novel_a"),)}  # as a search names them


def test_a_renamed_transition_is_renamed_everywhere() -> None:
    transitions = transitions_from_rows(rows(3))
    dropout = NameDropout(frozenset({"green"}), rate=0.999)
    renamed = replace_names(transitions, dropout, seed=1)
    for before, after in zip(transitions, renamed, strict=True):
        if "green" not in before.scene:
            assert after == before
            continue
        texts = [after.instruction, after.scene, *after.history, after.node, after.edge]
        assert not any("green" in t for t in [*texts, after.next_node])
        (placeholder,) = {w for w in PLACEHOLDERS if w in after.edge}
        assert placeholder in after.scene and placeholder in after.next_node
        assert NameAliases((("green", placeholder),)).restore(after.edge) == before.edge


def test_each_epoch_draws_its_own_renaming_and_a_rerun_draws_the_same(tmp_path: Path) -> None:
    train = transitions_from_rows(rows(9))
    tok = PlannerTokenizer.from_sys2_rows(rows(9))
    config = TrainingConfig(name_dropout=0.5, context_length=160)
    first, again = EpochItems(train, tok, config), EpochItems(train, tok, config)
    epochs = [[item.sequence.ids for item in first.epoch(e)] for e in range(3)]
    assert len({str(ids) for ids in epochs}) == 3
    assert [item.sequence.ids for item in again.epoch(1)] == epochs[1]
    placeholder_ids = {tok.ids[p] for p in PLACEHOLDERS} | {tok.ids[f" {p}"] for p in PLACEHOLDERS}
    assert any(placeholder_ids & set(ids) for ids in epochs[0])
    with pytest.raises(ValueError, match="name_dropout"):
        TrainingConfig(name_dropout=1.0)


def _train(tmp_path: Path, name_dropout: float) -> Path:
    data = tmp_path / "sys2.jsonl"
    data.write_text("".join(json.dumps(r) + "\n" for r in rows(12)))
    out = tmp_path / f"run-{name_dropout}"
    config = replace(synthetic.tiny_config("chain"), name_dropout=name_dropout)
    train_planner(data, out, config, progress=False)
    return out


@pytest.mark.parametrize("name_dropout", [0.3, 0.0])
def test_a_planner_trained_with_name_dropout_plans_for_a_colour_it_never_saw(
    tmp_path: Path, name_dropout: float
) -> None:
    planner = load_checkpoint(_train(tmp_path, name_dropout))

    def plan(**params: object) -> SearchResult:
        return search(
            planner.search_model(max_node_tokens=64),
            planner.grammar,
            INSTRUCTION,
            start("purple"),
            variant="chain",
            params=SearchParams(iterations=3, **params),  # type: ignore[arg-type]
        )

    # the LM alone: its own proposals, its own predicted nodes
    result = plan(fill=False, effects="off")
    wanted = ["grasp(purple block)", "place(purple block, bowl)"]
    if name_dropout > 0:
        assert result.edges == wanted and result.complete
        assert "purple block inside bowl" in result.plan[-1]
        assert not any("novel_" in n.scene for n in result.tree.nodes)
    else:  # the same training without dropout cannot: the placeholder is an untrained word
        assert result.edges != wanted
