"""What System 1 reads from the texts it is conditioned on (the edge and the scene-graph
text, parsed by `shared.scene_text`): hashed word features, and the relations an edge makes
true or false between a node and the (simulated or predicted) next node."""

from __future__ import annotations

import re
import zlib
from dataclasses import dataclass

import numpy as np

from shared.scene_text import normalized_relation_lines, read_subgoal

_WORD = re.compile(r"[a-z]+|\d+")


def stable_hash(word: str) -> int:
    return zlib.crc32(word.encode())


def hashed_words(text: str, dim: int) -> np.ndarray:
    """Feature hashing of the words and numbers of `text` (signed, L2-normalised): no
    vocabulary to ship, and an edge or instruction never seen in training still encodes."""
    out = np.zeros(dim, dtype=np.float32)
    for word in _WORD.findall(text.lower()):
        h = stable_hash(word)
        out[h % dim] += 1.0 if (h >> 16) & 1 else -1.0
    norm = float(np.linalg.norm(out))
    return out / norm if norm > 0 else out


@dataclass(frozen=True)
class EdgeEffects:
    """What an edge changes about the object it acts on, between the node it starts from and
    the (predicted) next node: relations it makes true and ones it makes false. Spatial order
    (`left of`) is left out: it shifts with every move and says nothing about the subgoal."""

    added: frozenset[str]
    removed: frozenset[str]

    def hold_in(self, scene: str) -> bool:
        now = normalized_relation_lines(scene)
        return self.added <= now and not (self.removed & now)


def edge_effects(edge: str, node: str, next_node: str) -> EdgeEffects:
    args = read_subgoal(edge).args
    if not args or not next_node.strip():
        return EdgeEffects(frozenset(), frozenset())
    subject = args[0]

    def about(lines: set[str]) -> frozenset[str]:
        return frozenset(
            line
            for line in lines
            if " left of " not in line and re.search(rf"(^| ){re.escape(subject)}( |$)", line)
        )

    before = about(normalized_relation_lines(node))
    after = about(normalized_relation_lines(next_node))
    return EdgeEffects(after - before, before - after)
