"""Start real service processes for integration tests (the launcher's own process code)."""

from __future__ import annotations

import os
import socket
import sys
from pathlib import Path

from shared.launcher.processes import ManagedProcess, http_ready

REPO_ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_app(
    name: str, app: str, log_dir: Path, env: dict[str, str] | None = None, timeout_s: float = 60.0
) -> tuple[ManagedProcess, str]:
    port = free_port()
    process = ManagedProcess(
        name=name,
        command=[sys.executable, "-m", "shared.serve", app, "--name", name, "--port", str(port)],
        log_path=log_dir / f"{name}.log",
        ready=http_ready(f"http://127.0.0.1:{port}/healthz"),
        env={"PYTHONPATH": str(REPO_ROOT), "HRI_LOG_LEVEL": "warning", **(env or {})},
        startup_timeout_s=timeout_s,
    )
    process.start()
    try:
        process.wait_healthy()
    except Exception:
        process.stop()
        raise
    return process, f"http://127.0.0.1:{port}"


def test_redis_url() -> str:
    return os.environ.get("HRI_TEST_REDIS_URL", "redis://127.0.0.1:6379/15")


def redis_answers(url: str) -> bool:
    import redis

    try:
        return bool(redis.Redis.from_url(url, socket_timeout=0.5).ping())
    except redis.RedisError:
        return False
