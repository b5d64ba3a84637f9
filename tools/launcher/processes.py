"""One managed child process: started with its own log file, waited on until its health
endpoint answers, stopped with SIGTERM then SIGKILL."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import httpx


class StartFailed(RuntimeError):
    def __init__(self, name: str, reason: str, log_tail: str) -> None:
        super().__init__(
            f"{name} failed to start: {reason}\n--- last lines of its log ---\n{log_tail}"
        )
        self.name = name


def port_is_free(host: str, port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def http_ready(url: str) -> Callable[[], bool]:
    def probe() -> bool:
        try:
            return httpx.get(url, timeout=1.0, trust_env=False).status_code == 200
        except httpx.HTTPError:
            return False

    return probe


def tail(path: Path, lines: int = 25) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return "(no log)"


@dataclass
class ManagedProcess:
    name: str
    command: list[str]
    log_path: Path
    ready: Callable[[], bool] | None = None
    env: dict[str, str] = field(default_factory=dict)
    startup_timeout_s: float = 60.0
    popen: subprocess.Popen[bytes] | None = None

    @property
    def pid(self) -> int | None:
        return self.popen.pid if self.popen else None

    def start(self) -> None:
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        log = self.log_path.open("ab")
        self.popen = subprocess.Popen(
            self.command,
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env={**os.environ, **self.env},
        )
        log.close()

    def alive(self) -> bool:
        return self.popen is not None and self.popen.poll() is None

    def wait_healthy(self, deadline: float | None = None) -> None:
        deadline = deadline or time.monotonic() + self.startup_timeout_s
        while time.monotonic() < deadline:
            if not self.alive():
                code = self.popen.returncode if self.popen else None
                raise StartFailed(self.name, f"exited with code {code}", tail(self.log_path))
            if self.ready is None or self.ready():
                return
            time.sleep(0.2)
        raise StartFailed(
            self.name, f"not healthy after {self.startup_timeout_s:.0f} s", tail(self.log_path)
        )

    def stop(self, grace_s: float = 10.0) -> None:
        if not self.alive() or self.popen is None:
            return
        self.popen.send_signal(signal.SIGTERM)
        try:
            self.popen.wait(grace_s)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait(5)


REPO_ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_app(
    name: str, app: str, log_dir: Path, env: dict[str, str] | None = None, timeout_s: float = 60.0
) -> tuple[ManagedProcess, str]:
    """One service on a free local port, healthy before it returns (tests, benchmarks and
    the CLARA evaluation start the real processes this way)."""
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
