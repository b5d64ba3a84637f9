"""Fault drills: real processes, and a Redis of their own that a drill may kill."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.support.processes import free_port
from tools.launcher.processes import ManagedProcess
from tools.launcher.redis_server import embedded_redis


class KillableRedis:
    """A real Redis server on a fixed port that a drill stops and starts again."""

    def __init__(self, run_dir: Path) -> None:
        self.port = free_port()
        self.run_dir = run_dir
        self.server: ManagedProcess | None = None

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> None:
        self.server = embedded_redis(self.port, self.run_dir)
        self.server.start()
        self.server.wait_healthy()

    def kill(self) -> None:
        if self.server is not None:
            self.server.stop(grace_s=2.0)


@pytest.fixture
def killable_redis(tmp_path: Path) -> Iterator[KillableRedis]:
    redis = KillableRedis(tmp_path / "redis-run")
    redis.start()
    yield redis
    redis.kill()
