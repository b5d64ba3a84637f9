"""Start real service processes for integration tests (the launcher's own process code)."""

from __future__ import annotations

import os

from tools.launcher.processes import REPO_ROOT, free_port, start_app

__all__ = ["REPO_ROOT", "free_port", "redis_answers", "start_app", "test_redis_url"]


def test_redis_url() -> str:
    return os.environ.get("HRI_TEST_REDIS_URL", "redis://127.0.0.1:6379/15")


def redis_answers(url: str) -> bool:
    import redis

    try:
        return bool(redis.Redis.from_url(url, socket_timeout=0.5).ping())
    except redis.RedisError:
        return False
