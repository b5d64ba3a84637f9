"""Joint trajectories of the persona robot: keyframes sampled smoothly at the control rate,
and the in-between that carries any configuration into a motion's start.

Keyframes are joined by a monotone cubic (Fritsch-Carlson slopes, as PCHIP, with zero
velocity at both ends): between two keyframes a joint never overshoots them, so a motion
whose keyframes are inside the joint limits stays inside them.

The in-between (section 4.3.5: "an optimization-based method aware of position and
velocity limits") is a minimum-jerk (quintic) blend q(s) = q0 + (q1 - q0)(10s^3 - 15s^4 +
6s^5), s = t / T, whose peak speed is 15/8 |q1 - q0| / T per joint. The smallest T that
keeps every joint under its velocity limit is T = max_j 15/8 |dq_j| / v_j: time-optimal
among such blends, and within the position limits since each joint moves monotonically
between two configurations inside them.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from shared.conventions import CONTROL_HZ

PEAK_SPEED = 15.0 / 8.0  # of the quintic blend, per unit of distance over its duration
SPEED_MARGIN = 0.95  # stay this far under the limits: sampling must not graze them


def _slopes(times: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Fritsch-Carlson slopes per keyframe and joint; zero at the ends and at extrema."""
    h = np.diff(times)[:, None]
    delta = np.diff(points, axis=0) / h
    slopes = np.zeros_like(points)
    w1 = 2 * h[1:] + h[:-1]
    w2 = h[1:] + 2 * h[:-1]
    same_sign = delta[:-1] * delta[1:] > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
    slopes[1:-1] = np.where(same_sign, harmonic, 0.0)
    return slopes


def sample_keyframes(
    keyframes: list[tuple[float, np.ndarray]], hz: float = CONTROL_HZ
) -> np.ndarray:
    """(T, D) joint positions at `hz` from the first keyframe's time to the last's."""
    times = np.array([t for t, _ in keyframes], dtype=np.float64)
    points = np.stack([q for _, q in keyframes]).astype(np.float64)
    if np.any(np.diff(times) <= 0):
        raise ValueError("keyframe times must increase")
    spline = CubicHermiteSpline(times, points, _slopes(times, points), axis=0)
    ticks = math.floor((times[-1] - times[0]) * hz + 1e-9) + 1
    return np.asarray(spline(times[0] + np.arange(ticks) / hz))


def blend_duration(q0: np.ndarray, q1: np.ndarray, velocity_limit: np.ndarray) -> float:
    """The shortest quintic blend q0 -> q1 (s) under `SPEED_MARGIN` of every limit."""
    return float(np.max(PEAK_SPEED * np.abs(q1 - q0) / (SPEED_MARGIN * velocity_limit)))


def in_between(
    q0: np.ndarray, q1: np.ndarray, velocity_limit: np.ndarray, hz: float = CONTROL_HZ
) -> np.ndarray:
    """(N, D) samples after q0 up to and excluding q1 (empty when q0 == q1): the command
    stream that brings the robot from q0 to where the next trajectory starts."""
    duration = blend_duration(q0, q1, velocity_limit)
    steps = math.ceil(duration * hz - 1e-9)
    if steps <= 0:
        return np.zeros((0, q0.shape[0]))
    s = np.arange(1, steps) / steps
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    return q0 + np.outer(shape, q1 - q0)
