"""A small word-level tokenizer for the planner's text: instructions, scene-graph texts
(nodes, section 3.4.3) and subgoal labels (edges).

The seed's System 2 autoregresses node and edge strings token by token (section 3.4.3, the
products over w_j); it does not fix a tokenizer. This one is deterministic, dependency-free
and lossless: text is cut GPT-2 style into pieces (a word, a number or one punctuation mark,
each with its leading space; newlines and other whitespace on their own), every piece seen
in the training file is a token, and a piece never seen falls back to its characters (every
character seen is a token too), so `decode(encode(text)) == text` for any text whose
characters occur in the training file. Scene-graph pixel coordinates stay whole numbers
("(130, 10)" is `(`, `130`, `,`, ` 10`, `)`). The vocabulary is a JSON list: no pickle.
"""

from __future__ import annotations

import json
import re
from collections import Counter
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, Protocol

from shared.scene_text import DONE_EDGE

# The stand-ins the planner writes for names it never saw (novel_names.py); every
# vocabulary holds them so that any planner can write them.
PLACEHOLDERS = ("novel_a", "novel_b", "novel_c", "novel_d")

PAD, UNK, BOS, EOS, SEP, NODE, EDGE = (
    "<pad>",
    "<unk>",
    "<bos>",
    "<eos>",
    "<sep>",
    "<node>",
    "<edge>",
)
SPECIAL_TOKENS = (PAD, UNK, BOS, EOS, SEP, NODE, EDGE)
FORMAT = "vine-planner-tokenizer/1"
SYS2_TEXT_FIELDS = ("instruction", "node", "next_node", "edge", "delta")

# Every character falls in one alternative, so the pieces always concatenate back to the text.
_PIECE = re.compile(r" ?[A-Za-z_]+| ?\d+| ?[^\sA-Za-z\d]|\n|\s")


def pieces(text: str) -> list[str]:
    """Cut text into the pieces the vocabulary is made of (lossless: they join back)."""
    return _PIECE.findall(text)


class TokenCodec(Protocol):
    """What the sequence layout and the decoders need from a tokenizer: a stand-in backbone
    (a pretrained causal LM) wraps its own tokenizer, with the special tokens added, in this."""

    pad_id: int
    bos_id: int
    eos_id: int
    sep_id: int
    node_id: int
    edge_id: int

    @property
    def special_ids(self) -> frozenset[int]: ...

    def encode(self, text: str) -> list[int]: ...

    def decode(self, ids: Sequence[int]) -> str: ...


class PlannerTokenizer:
    """Word-level vocabulary: the special tokens first (ids 0-6), then the pieces."""

    def __init__(self, vocabulary: Sequence[str]) -> None:
        if tuple(vocabulary[: len(SPECIAL_TOKENS)]) != SPECIAL_TOKENS:
            raise ValueError(f"the vocabulary must start with the special tokens {SPECIAL_TOKENS}")
        if len(set(vocabulary)) != len(vocabulary):
            raise ValueError("the vocabulary has duplicate tokens")
        self.vocabulary = list(vocabulary)
        self.ids = {token: i for i, token in enumerate(self.vocabulary)}
        self.pad_id, self.unk_id, self.bos_id, self.eos_id = 0, 1, 2, 3
        self.sep_id, self.node_id, self.edge_id = 4, 5, 6

    def __len__(self) -> int:
        return len(self.vocabulary)

    @property
    def special_ids(self) -> frozenset[int]:
        return frozenset(range(len(SPECIAL_TOKENS)))

    @classmethod
    def build(
        cls, texts: Iterable[str], *, min_count: int = 1, max_size: int | None = None
    ) -> PlannerTokenizer:
        """Pieces seen at least `min_count` times (the most frequent `max_size`, ties in
        lexical order so the result does not depend on the order of the texts) plus every
        character seen, for the fallback."""
        counts: Counter[str] = Counter()
        chars: set[str] = set()
        for text in texts:
            counts.update(pieces(text))
            chars.update(text)
        kept = sorted(
            (p for p, c in counts.items() if c >= min_count), key=lambda p: (-counts[p], p)
        )
        if max_size is not None:
            kept = kept[: max(0, max_size - len(SPECIAL_TOKENS) - len(chars))]
        vocabulary = list(SPECIAL_TOKENS) + sorted(set(kept) | chars)
        return cls(vocabulary)

    @classmethod
    def from_sys2_rows(
        cls,
        rows: Iterable[dict[str, Any]],
        **kwargs: Any,
    ) -> PlannerTokenizer:
        """Vocabulary of the D_sys2 text fields (instruction, node, next_node, edge); the
        done edge is added so the planner can always say it is finished, the placeholders
        of unseen names so that it can write those."""

        def texts() -> Iterable[str]:
            yield DONE_EDGE
            yield "\n- \n+ "  # the markers of scene deltas (scene_delta.py)
            # the stand-ins of unseen names (novel_names.py), at a line's start and after a space
            yield "\n".join(PLACEHOLDERS) + "\n " + " ".join(PLACEHOLDERS)
            for row in rows:
                for name in SYS2_TEXT_FIELDS:
                    if name in row:  # "delta" (the world model's output) is derived
                        yield str(row[name])

        return cls.build(texts(), **kwargs)

    @classmethod
    def from_sys2_file(cls, path: Path, **kwargs: Any) -> PlannerTokenizer:
        with path.open() as f:
            rows = [json.loads(line) for line in f if line.strip()]
        return cls.from_sys2_rows(rows, **kwargs)

    def encode(self, text: str) -> list[int]:
        ids: list[int] = []
        for piece in pieces(text):
            if piece in self.ids:
                ids.append(self.ids[piece])
            else:
                ids.extend(self.ids.get(ch, self.unk_id) for ch in piece)
        return ids

    def decode(self, ids: Sequence[int], *, skip_special: bool = True) -> str:
        specials = self.special_ids
        return "".join(self.vocabulary[i] for i in ids if not (skip_special and int(i) in specials))

    def to_json(self) -> dict[str, Any]:
        return {"format": FORMAT, "vocabulary": self.vocabulary}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> PlannerTokenizer:
        if data.get("format") != FORMAT:
            raise ValueError(f"not a planner tokenizer file: format {data.get('format')!r}")
        return cls(data["vocabulary"])

    def save(self, path: Path) -> None:
        path.write_text(json.dumps(self.to_json(), ensure_ascii=False, indent=0))

    @classmethod
    def load(cls, path: Path) -> PlannerTokenizer:
        return cls.from_json(json.loads(path.read_text()))
