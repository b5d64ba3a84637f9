"""A robust reading of the feasibility answer (section 3.8.2): the seed reads "yes" in the
generated text; we first compare the probability the model gives to yes-like and no-like
first tokens, and fall back to the text only when neither appears among the alternatives."""

from __future__ import annotations

import math
import re

_YES = re.compile(r"^\W*(yes|yeah|yep|sure|i can)\b", re.IGNORECASE)
_NO = re.compile(r"^\W*(no|nope|i cannot|i can't|cannot)\b", re.IGNORECASE)


def reads_yes(text: str, first_token_alternatives: dict[str, float] | None) -> bool:
    if first_token_alternatives:
        yes = sum(
            math.exp(lp)
            for t, lp in first_token_alternatives.items()
            if t.strip().lower().startswith("yes")
        )
        no = sum(
            math.exp(lp)
            for t, lp in first_token_alternatives.items()
            if t.strip().lower() in ("no", "no,", "no.")
        )
        if yes or no:
            return yes >= no
    if _YES.search(text):
        return True
    if _NO.search(text):
        return False
    return "yes" in text.lower()
