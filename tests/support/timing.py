"""One setting for every deadline in the tests, so a slow or loaded machine passes where a
fast one does: a wait polls until `deadline_s(base)` seconds, never asserting on speed.
`HRI_TEST_TIME_SCALE` (default 1) multiplies every base, which is itself generous."""

from __future__ import annotations

import os


def time_scale() -> float:
    return max(1.0, float(os.environ.get("HRI_TEST_TIME_SCALE", "1")))


def deadline_s(base_s: float) -> float:
    return base_s * time_scale()
