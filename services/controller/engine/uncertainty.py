"""The within-chunk uncertainty of section 3.5.6's replanning monitor: sample several chunks
for one query and measure how much they disagree (the variance across samples, averaged
over the chunk's steps and action dimensions, in the policy's normalised action space)."""

from __future__ import annotations

import numpy as np


def chunk_variance(chunks: np.ndarray) -> np.ndarray:
    """(B, samples, H, D) -> (B,). Zero with a single sample."""
    if chunks.shape[1] < 2:
        return np.zeros(chunks.shape[0])
    return chunks.var(axis=1).mean(axis=(1, 2))


class UncertaintyMonitor:
    """Trips after `patience` consecutive queries above `threshold`, then re-arms."""

    def __init__(self, threshold: float, patience: int = 2) -> None:
        self.threshold = threshold
        self.patience = patience
        self.streak = 0

    def update(self, variance: float) -> bool:
        self.streak = self.streak + 1 if variance > self.threshold else 0
        if self.streak >= self.patience:
            self.streak = 0
            return True
        return False
