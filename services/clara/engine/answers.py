"""An answer to a grounded question, read against the samples it was asked about (our
addition to section 3.8.2's dialogue).

A grounded question offers the scene entities the samples split on ("Which one should I
grab: banana or apple?"), so the plans for each option are already among the samples. When
the answer names exactly one option, the decision is those samples' consensus, with no new
sampling: a small planner given `robot question / user answer` lines in its prompt often
samples the same split again, or ignores the answer. An answer that names no option, or
several, goes back to the seed's way: the dialogue is appended and the command classified
again.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

_WORD = re.compile(r"[a-z0-9]+")


def _words(text: str) -> list[str]:
    return _WORD.findall(text.lower())


def _contains(haystack: list[str], needle: list[str]) -> bool:
    n = len(needle)
    return n > 0 and any(haystack[i : i + n] == needle for i in range(len(haystack) - n + 1))


def answered_option(answer: str, options: Sequence[str]) -> str | None:
    """The one offered option the answer names: by its whole name ("the apple"), or else by
    the words that set it apart from the other options ("the red one" among "red block" and
    black block"; "blue shirt" among people wearing shirts of three colours). None when the
    answer names no option or more than one."""
    said = _words(answer)
    whole = [o for o in options if _contains(said, _words(o))]
    # "blue block" in "the blue block" also contains "block" when both are options.
    whole = [o for o in whole if not any(o != w and _contains(_words(w), _words(o)) for w in whole)]
    if len(whole) == 1:
        return whole[0]
    if whole:
        return None
    named = []
    for option in options:
        others = {w for other in options if other != option for w in _words(other)}
        distinctive = [w for w in _words(option) if w not in others]
        if distinctive and all(w in said for w in distinctive):
            named.append(option)
    return named[0] if len(named) == 1 else None
