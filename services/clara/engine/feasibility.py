"""A robust reading of the feasibility answer (section 3.8.2).

The seed reads "yes" in the generated text. Small models answer "no" to almost anything
(SmolLM2-135M puts ~0.35 on " No" and ~0.27 on " Yes" whatever the goal), so we read the
log-odds of yes-like against no-like first tokens and compare them with the log-odds the
same prompt gets for two anchors in the same batch: one of the robot's own demonstration
goals (feasible by construction) and a goal no robot can do. The decision boundary is their
midpoint; a calibration in the spirit of Zhao et al. (2021, "Calibrate before use"), whose
single content-free anchor ("N/A") proved too far from real goals for this model. Without
alternatives (a server that returns no logprobs) the text is read as in the seed.
"""

from __future__ import annotations

import math
import re

INFEASIBLE_ANCHOR = "fly to the moon and bring back a rock"
_YES = re.compile(r"^\W*(yes|yeah|yep|sure|i can)\b", re.IGNORECASE)
_NO = re.compile(r"^\W*(no|nope|i cannot|i can't|cannot)\b", re.IGNORECASE)


def yes_no_log_odds(alternatives: dict[str, float] | None) -> float | None:
    if not alternatives:
        return None
    yes = sum(math.exp(lp) for t, lp in alternatives.items() if t.strip().lower().startswith("yes"))
    no = sum(
        math.exp(lp) for t, lp in alternatives.items() if t.strip().lower().rstrip(",.") == "no"
    )
    if not yes and not no:
        return None
    floor = math.exp(min(alternatives.values())) / 2  # unseen: below the last alternative
    return math.log(yes or floor) - math.log(no or floor)


def text_says_yes(text: str) -> bool:
    if _YES.search(text):
        return True
    if _NO.search(text):
        return False
    return "yes" in text.lower()


def boundary(
    feasible_anchor: dict[str, float] | None, infeasible_anchor: dict[str, float] | None
) -> float | None:
    high, low = yes_no_log_odds(feasible_anchor), yes_no_log_odds(infeasible_anchor)
    if high is None or low is None or high <= low:
        return None  # the anchors do not separate: no calibration to trust
    return (high + low) / 2


def reads_yes(
    text: str, alternatives: dict[str, float] | None, decision_boundary: float | None = None
) -> bool:
    odds = yes_no_log_odds(alternatives)
    if odds is None:
        return text_says_yes(text)
    return odds > (decision_boundary if decision_boundary is not None else 0.0)
