"""Predictive uncertainty by context sampling, Eq. 3.5: the mean pairwise Euclidean distance
between the embeddings of each task keyword across the H samples, averaged over keywords.

Keywords are the action name and its argument at every step (template text such as
`robot.` is removed before embedding). Samples of different lengths are aligned by step;
a sample that has ended contributes the keyword `done`. Multi-step plans get a sigma per
step and their mean.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass

import numpy as np

from services.clara.engine.action_grammar import ParsedPlan

Embed = Callable[[list[str]], Awaitable[np.ndarray]]  # texts -> (N, d) unit vectors


def pairwise_dispersion(vectors: np.ndarray) -> float:
    """2 / (H (H - 1)) * sum_{i<j} ||z_i - z_j||."""
    h = len(vectors)
    if h < 2:
        return 0.0
    diff = vectors[:, None, :] - vectors[None, :, :]
    distances = np.linalg.norm(diff, axis=-1)
    return float(distances[np.triu_indices(h, 1)].mean())


@dataclass(frozen=True)
class Dispersion:
    sigma: float
    per_step: tuple[float, ...]


def keyword_table(plans: Sequence[ParsedPlan], max_steps: int = 4) -> list[list[list[str]]]:
    """[step][keyword k][sample i] -> text; unparseable samples give `unparseable`."""
    steps = min(max_steps, max((len(p.actions) for p in plans), default=0)) or 1
    table = []
    for s in range(steps):
        verbs, args = [], []
        for plan in plans:
            if not plan.ok and not plan.actions:
                verbs.append("unparseable")
                args.append("unparseable")
            elif s < len(plan.actions):
                verbs.append(plan.actions[s].action.replace("_", " "))
                args.append(plan.actions[s].argument or "nothing")
            else:
                verbs.append("done")
                args.append("done")
        table.append([verbs, args])
    return table


async def context_sampling_sigma(
    plans: Sequence[ParsedPlan], embed: Embed, max_steps: int = 4
) -> Dispersion:
    table = keyword_table(plans, max_steps)
    vocabulary = sorted({w for step in table for column in step for w in column})
    vectors = await embed(vocabulary)
    index = {w: vectors[i] for i, w in enumerate(vocabulary)}
    per_step = []
    for step in table:
        per_keyword = [pairwise_dispersion(np.stack([index[w] for w in column])) for column in step]
        per_step.append(float(np.mean(per_keyword)))
    return Dispersion(sigma=float(np.mean(per_step)), per_step=tuple(per_step))
