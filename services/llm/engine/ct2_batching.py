"""Which prompts of a request CTranslate2 decodes together, and with what shared prefix.

CTranslate2's `generate_batch` forwards a batch's prompts at once only up to the shortest
of them; the rest of each longer prompt is fed one token per decoding step (as its
documentation of `include_prompt_in_result` says). A decoding step reads every weight once,
so on a CPU it costs about as much as prefilling ~25 tokens, and the ten prompts of a CLARA
decision (211 to 399 tokens) in one batch would spend ~190 steps on their prompts alone;
one call per prompt instead decodes ten times. The prompts are therefore sorted by length
and cut into runs by dynamic programming over a cost model in prefilled-token units:

    cost(run) = prefilled tokens + (length spread + decode steps) * (step + row_step * rows)

and each run is one `generate_batch` call. Within a run the prompts' common token prefix
goes in as CTranslate2's `static_prompt`, prefilled once and copied to every row, so the n
samples of one prompt (or prompts that extend one context) share their prefill.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from services.llm.engine.prefix_cache import common_prefix

# Below this many shared tokens a static prompt saves less than it costs to copy.
MIN_STATIC = 8


@dataclass(frozen=True)
class StepCost:
    """A decoding step of one row and each further row, in units of one prefilled token
    (measured with SmolLM2-135M int8 on one core: ~0.65 ms a prefilled token, a step
    ~15 ms + ~1.1 ms a row)."""

    step: float = 23.0
    row_step: float = 1.7


@dataclass(frozen=True)
class Run:
    prompts: tuple[int, ...]  # indices into the request's prompts, shortest first
    static: int  # leading tokens shared by all of them, given as the static prompt (0: none)


def _static(shared: int, shortest: int, varying: bool) -> int:
    # Every row keeps at least one start token; with prompts of different lengths at least
    # two, so CTranslate2 forwards a prefix at once (with none it returns the prompt tokens
    # it steps through as generated ones).
    static = min(shared, shortest - (2 if varying else 1))
    return static if static >= MIN_STATIC else 0


def plan_runs(
    encoded: Sequence[Sequence[int]],
    n: int,
    decode_steps: int,
    max_rows: int,
    cost: StepCost = StepCost(),
) -> list[Run]:
    """Runs covering every prompt once, of at most `max_rows` rows (prompts x n) each, where
    they fit (a prompt whose n alone exceeds it is a run of its own, split by the caller)."""
    order = sorted(range(len(encoded)), key=lambda p: (len(encoded[p]), p))
    lengths = [len(encoded[p]) for p in order]
    k = len(order)
    best = [0.0] + [float("inf")] * k
    cut = [0] * (k + 1)
    for end in range(1, k + 1):
        shared = lengths[end - 1]
        for start in range(end - 1, -1, -1):
            rows = (end - start) * n
            if rows > max_rows and end - start > 1:
                break
            if start < end - 1:
                shared = min(shared, common_prefix(encoded[order[start]], encoded[order[end - 1]]))
            price = _price(lengths[start], lengths[end - 1], shared, rows, decode_steps, cost)
            if best[start] + price < best[end]:
                best[end], cut[end] = best[start] + price, start
    runs = []
    end = k
    while end > 0:
        start = cut[end]
        members = tuple(order[start:end])
        shared = min(
            (common_prefix(encoded[members[0]], encoded[p]) for p in members[1:]),
            default=lengths[end - 1],
        )
        runs.append(
            Run(members, _static(shared, lengths[start], lengths[start] != lengths[end - 1]))
        )
        end = start
    return runs[::-1]


def _price(
    shortest: int, longest: int, shared: int, rows: int, decode_steps: int, cost: StepCost
) -> float:
    varying = shortest != longest
    if varying and shortest < 2:
        return float("inf")  # a one-token prompt decodes only beside prompts as short
    static = _static(shared, shortest, varying)
    prefilled = static + rows * (shortest - static - 1)
    steps = (longest - shortest) + decode_steps
    return prefilled + steps * (cost.step + cost.row_step * rows)
