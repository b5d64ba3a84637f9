"""Test hygiene for the persona service on a shared Redis."""

from __future__ import annotations

import redis


def forget_stopped_jobs(redis_url: str) -> None:
    """Infusion jobs an interrupted earlier run left active on this Redis would be resumed
    by the service under test and queue its own job behind them."""
    redis.Redis.from_url(redis_url).delete("hri:persona:jobs:active")
