"""Automatic checks of CLARA's words (issue: questions and reasons a person would accept).

A question passes when it offers at least two of the scene's own entities as options (the
plausible answers to an ambiguous command are things the robot can act on here). A reason
passes when it names what the command asks for that the robot lacks: a content word of the
command that is neither one of the robot's actions nor part of a scene entity's name (the
missing action or object), compared by word stem. Both are lexical checks, deliberately
simple so that anyone can recompute them from the records."""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

STOPWORDS = frozenset(
    "a an the me my you your our it its this that these those some any to of in on at for "
    "with from into onto up out off and or but please can could would will should i we us "
    "him her them they is are be do get want need like make just all every one".split()
)
_WORD = re.compile(r"[a-z]+")


def _stem(word: str) -> str:
    for suffix in ("ing", "ed", "es", "s"):
        if word.endswith(suffix) and len(word) - len(suffix) >= 3:
            word = word[: -len(suffix)]
            break
    return word[:-1] if len(word) > 3 and word[-1] == word[-2] else word  # mopp -> mop


def _stems(text: str) -> set[str]:
    return {_stem(w) for w in _WORD.findall(text.lower())}


def named_entities(text: str, names: Iterable[str]) -> set[str]:
    """The scene names the text contains, longest first so "cup" inside "blue cup" is one."""
    lowered, found = f" {text.lower()} ", set()
    for name in sorted({n.lower() for n in names}, key=len, reverse=True):
        pattern = rf"\b{re.escape(name)}\b"
        if re.search(pattern, lowered):
            found.add(name)
            lowered = re.sub(pattern, " ", lowered)
    return found


def question_names_options(question: str | None, names: Sequence[str]) -> bool:
    return bool(question) and len(named_entities(question or "", names)) >= 2


def missing_words(goal: str, actions: Sequence[str], names: Sequence[str]) -> set[str]:
    """Stems of the command's content words that no action and no scene entity covers."""
    covered = set().union(*(_stems(a.replace("_", " ")) for a in actions), *map(_stems, names))
    return {
        _stem(w)
        for w in _WORD.findall(goal.lower())
        if w not in STOPWORDS and len(w) >= 3 and _stem(w) not in covered
    }


def reason_names_missing(
    reason: str | None, goal: str, actions: Sequence[str], names: Sequence[str]
) -> bool:
    missing = missing_words(goal, actions, names)
    return bool(reason) and bool(missing & _stems(reason or ""))
