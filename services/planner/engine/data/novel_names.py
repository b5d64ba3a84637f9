"""Object names the planner never saw, written through placeholder words.

The embedded planner's vocabulary holds the words of its training scenes only. An unseen
object (the drawer task's bottle, the plug task's oval charger) is encoded letter by letter,
and a model that never wrote letters cannot name it in an edge or a predicted node: its
proposals skip the object (section 3.5's unseen splits), or, with the bottle, nothing but
`<done>` passed the consistency filter at the root.

So a scene's unseen name words are swapped for reserved placeholder words (`novel_a`,
`novel_b`, ...) before the model reads them, and swapped back in what it writes (the
delexicalisation of task-oriented dialogue systems). Training teaches the placeholders by
name dropout: each transition has each of its varying name words (those that differ between
training scenes: `round`, `spam`, `box`; not `gripper` or `drawer`) replaced with a
placeholder (assigned as a search assigns them) at a rate `name_dropout`, redrawn every
epoch, everywhere in the transition (instruction, s0, history, node, edge, next node) so
the text stays consistent. The
placeholder then stands for "an object of this role whose name is new", and a search plans
with it as it would with the names it stood for in training.

Both backbones read the planner's word-level vocabulary (the pretrained one starts its
embeddings from the LM's), so both use this. A checkpoint whose vocabulary has no
placeholders (trained before them) reads unseen names letter by letter, as it was trained.
"""

from __future__ import annotations

import random
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace

from services.planner.engine.data.dataset import Transition
from services.planner.engine.text.scene_delta import canonical
from services.planner.engine.text.sequences import PlanContext
from services.planner.engine.text.tokenizer import PLACEHOLDERS
from shared.scene_text import scene_entities

_WORD = re.compile(r"[A-Za-z_]+")


def name_words(scene: str) -> set[str]:
    """The words of a scene-graph text's node names (`spam can` -> spam, can)."""
    return {w for name in scene_entities(scene) for w in _WORD.findall(name)}


def _pattern(word: str) -> re.Pattern[str]:
    # a whole word, and not the scene graph's own `box [x0 y0 x1 y1]` (a name may be `box`)
    return re.compile(rf"(?<![A-Za-z_]){re.escape(word)}(?![A-Za-z_])(?! \[)")


@dataclass(frozen=True)
class NameAliases:
    """Word <-> placeholder pairs for one scene; `hide` and `restore` are inverses on the
    texts of that scene (neither side occurs in the other's text as a word)."""

    pairs: tuple[tuple[str, str], ...] = ()

    def __bool__(self) -> bool:
        return bool(self.pairs)

    @classmethod
    def for_texts(cls, texts: Iterable[str], knows: Callable[[str], bool]) -> NameAliases:
        """Aliases for the name words of `texts` (scene-graph texts) that `knows` rejects,
        in sorted order, as many as there are placeholders not already used as words."""
        texts = list(texts)
        words: set[str] = set()
        for text in texts:
            words |= name_words(text)
        unknown = sorted(w for w in words if not knows(w) and w not in PLACEHOLDERS)
        present = {w for text in texts for w in _WORD.findall(text)}
        free = [p for p in PLACEHOLDERS if p not in present]
        return cls(tuple(zip(unknown, free, strict=False)))

    def hide(self, text: str) -> str:
        for word, placeholder in self.pairs:
            text = _pattern(word).sub(placeholder, text)
        return text

    def restore(self, text: str) -> str:
        for word, placeholder in self.pairs:
            text = _pattern(placeholder).sub(word, text)
        return text

    def hide_scene(self, scene: str) -> str:
        return canonical(self.hide(scene)) if self else scene  # names set the line order

    def restore_scene(self, scene: str) -> str:
        return canonical(self.restore(scene)) if self else scene

    def hide_context(self, ctx: PlanContext) -> PlanContext:
        if not self:
            return ctx
        return PlanContext(
            self.hide(ctx.instruction),
            self.hide_scene(ctx.scene),
            tuple(self.hide(edge) for edge in ctx.history),
        )


def vocabulary_knows(vocabulary: Iterable[str]) -> Callable[[str], bool] | None:
    """The planner tokenizer's test of a name word (a whole piece, with or without a
    leading space), or None when the vocabulary has no placeholders (a checkpoint trained
    before them: its names are left as they are)."""
    pieces = set(vocabulary)
    if not all(p in pieces and f" {p}" in pieces for p in PLACEHOLDERS):
        return None
    return lambda word: word in pieces or f" {word}" in pieces


@dataclass(frozen=True)
class NameDropout:
    """Training's side: which name words vary between the training scenes, and a draw of
    aliases for one transition."""

    words: frozenset[str]
    rate: float

    @classmethod
    def from_scenes(cls, scenes: Iterable[str], rate: float) -> NameDropout:
        """The name words found in some training scenes (s0) but not in all of them."""
        per_scene = [name_words(s) for s in scenes]
        if not per_scene or rate <= 0.0:
            return cls(frozenset(), rate)
        everywhere = set.intersection(*per_scene)
        return cls(frozenset(set.union(*per_scene) - everywhere), rate)

    def draw(self, scene: str, rng: random.Random) -> NameAliases:
        """Each varying word of `scene` replaced at `rate`, by the placeholders in the order
        a search gives them (`NameAliases.for_texts`: sorted words, `novel_a` first), so
        that training sees them as search will."""
        chosen = [w for w in sorted(self.words & name_words(scene)) if rng.random() < self.rate]
        return NameAliases(tuple(zip(chosen, PLACEHOLDERS, strict=False)))


def replace_names(
    transitions: Sequence[Transition], dropout: NameDropout, seed: int
) -> list[Transition]:
    """One name-dropout draw over `transitions` (seeded): each aliased one has all its
    texts aliased, so instruction, s0, history, node, edge and next node agree."""
    rng = random.Random(seed)
    out = []
    for t in transitions:
        aliases = dropout.draw(t.scene, rng)
        if not aliases:
            out.append(t)
            continue
        ctx = aliases.hide_context(t.context)
        out.append(
            replace(
                t,
                instruction=ctx.instruction,
                scene=ctx.scene,
                history=ctx.history,
                node=aliases.hide_scene(t.node),
                edge=aliases.hide(t.edge),
                next_node=aliases.hide_scene(t.next_node),
            )
        )
    return out
