"""Metrics of the evaluation tables: AUROC (clear vs uncertain), the ROC curve, three-way
accuracy, and question F1 (asking a question counts as positive, an ambiguous label is the
truth). Plain numpy: the harness must not pull a metrics library into the service image."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np


def auroc(scores: Sequence[float], positive: Sequence[bool]) -> float:
    """Probability that a random positive scores above a random negative (ties count half):
    the Mann-Whitney form of the area under the ROC curve. NaN when a class is missing."""
    s = np.asarray(scores, dtype=float)
    y = np.asarray(positive, dtype=bool)
    pos, neg = s[y], s[~y]
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    greater = (pos[:, None] > neg[None, :]).sum()
    ties = (pos[:, None] == neg[None, :]).sum()
    return float((greater + 0.5 * ties) / (len(pos) * len(neg)))


def roc_curve(scores: Sequence[float], positive: Sequence[bool]) -> tuple[np.ndarray, np.ndarray]:
    """(false positive rate, true positive rate) at every distinct threshold, from (0, 0)."""
    s = np.asarray(scores, dtype=float)
    y = np.asarray(positive, dtype=bool)
    thresholds = np.unique(s)[::-1]
    p, n = max(int(y.sum()), 1), max(int((~y).sum()), 1)
    fpr = [0.0] + [float(((s >= t) & ~y).sum() / n) for t in thresholds]
    tpr = [0.0] + [float(((s >= t) & y).sum() / p) for t in thresholds]
    return np.array(fpr), np.array(tpr)


def accuracy(predicted: Sequence[str], truth: Sequence[str]) -> float:
    if not truth:
        return float("nan")
    return float(np.mean([p == t for p, t in zip(predicted, truth, strict=True)]))


def f1(predicted: Sequence[bool], truth: Sequence[bool]) -> float:
    tp = sum(p and t for p, t in zip(predicted, truth, strict=True))
    fp = sum(p and not t for p, t in zip(predicted, truth, strict=True))
    fn = sum(t and not p for p, t in zip(predicted, truth, strict=True))
    if tp == 0:
        return 0.0
    return 2 * tp / (2 * tp + fp + fn)


def percentile_threshold(sigmas: Sequence[float], percentile: float) -> float:
    """Section 3.8.1: the threshold is a percentile of sigma over clear commands."""
    return float(np.percentile(np.asarray(sigmas, dtype=float), percentile))


def bootstrap_ci(
    statistic: Callable[[np.ndarray], float],
    n: int,
    resamples: int = 1000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile bootstrap interval of `statistic(indices)` over the n commands, resampled
    with replacement; resamples where the statistic is undefined (NaN) are left out."""
    if n == 0:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    values = np.array([statistic(rng.integers(0, n, n)) for _ in range(resamples)])
    values = values[~np.isnan(values)]
    if len(values) == 0:
        return float("nan"), float("nan")
    tail = (1 - level) / 2 * 100
    low, high = np.percentile(values, [tail, 100 - tail])
    return float(low), float(high)
