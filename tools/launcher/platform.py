"""The whole platform as child processes: Redis (embedded unless `REDIS_URL` is set), every
service in the registry, then the gateway. Services start in parallel and are each waited on
until healthy; the first that fails stops the rest and is reported with its log tail."""

from __future__ import annotations

import logging
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from shared.registry import GATEWAY, SERVICES, ServiceSpec
from tools.launcher.processes import ManagedProcess, StartFailed, http_ready, port_is_free
from tools.launcher.redis_server import embedded_redis

log = logging.getLogger("launcher")
REPO_ROOT = Path(__file__).resolve().parents[2]


def default_run_dir() -> Path:
    return Path(os.environ.get("HRI_RUN_DIR", REPO_ROOT / ".run"))


MAX_BACKOFF_S = 30.0
STABLE_S = 60.0  # a process that ran this long since its restart is back to the first backoff


@dataclass
class RestartRecord:
    count: int = 0
    backoff_s: float = 1.0
    started_at: float = 0.0
    due_at: float | None = None


class Platform:
    def __init__(self, run_dir: Path | None = None, host: str = "127.0.0.1") -> None:
        self.run_dir = run_dir or default_run_dir()
        self.host = host
        self.processes: list[ManagedProcess] = []
        self.restarts: dict[str, RestartRecord] = {}
        self.env: dict[str, str] = {}

    @property
    def logs(self) -> Path:
        return self.run_dir / "logs"

    def _service_process(self, spec: ServiceSpec, port: int) -> ManagedProcess:
        command = spec.command(self.host, port)
        command[0] = sys.executable  # the venv's interpreter, not whatever `python` is
        return ManagedProcess(
            name=spec.name,
            command=command,
            log_path=self.logs / f"{spec.name}.log",
            ready=http_ready(f"http://127.0.0.1:{port}/healthz"),
            env=dict(self.env),
            startup_timeout_s=spec.startup_timeout_s,
        )

    def _plan_ports(self) -> dict[str, int]:
        ports = {spec.name: spec.resolved_port() for spec in (GATEWAY, *SERVICES.values())}
        busy = [
            f"{name}:{port}" for name, port in ports.items() if not port_is_free(self.host, port)
        ]
        if busy:
            raise StartFailed(
                "platform",
                f"ports already in use ({', '.join(busy)}); is the "
                "platform already up? (`make status`, `make down`)",
                "",
            )
        return ports

    def start(self) -> None:
        self.logs.mkdir(parents=True, exist_ok=True)
        ports = self._plan_ports()
        self.env = {"PYTHONUNBUFFERED": "1", "PYTHONPATH": str(REPO_ROOT)}
        try:
            if not os.environ.get("REDIS_URL"):
                redis_port = int(os.environ.get("HRI_REDIS_PORT", "6390"))
                if not port_is_free(self.host, redis_port):
                    raise StartFailed(
                        "redis", f"port {redis_port} in use; set HRI_REDIS_PORT or REDIS_URL", ""
                    )
                redis = embedded_redis(redis_port, self.run_dir)
                self._launch([redis])
                self.env["REDIS_URL"] = f"redis://127.0.0.1:{redis_port}/0"
            for spec in SERVICES.values():
                self.env[spec.url_env] = f"http://127.0.0.1:{ports[spec.name]}"
            self.env.setdefault(
                "LLM_BASE_URL",
                os.environ.get("LLM_BASE_URL", f"http://127.0.0.1:{ports['llm']}/v1"),
            )
            self._launch([self._service_process(s, ports[s.name]) for s in SERVICES.values()])
            self._launch([self._service_process(GATEWAY, ports[GATEWAY.name])])
        except BaseException:
            self.stop()
            raise

    def _launch(self, group: list[ManagedProcess]) -> None:
        for process in group:
            process.start()
            self.processes.append(process)
            log.info("started", extra={"service": process.name, "pid": process.pid})
        deadline = {p.name: time.monotonic() + p.startup_timeout_s for p in group}
        pending = list(group)
        while pending:
            for process in list(pending):
                if self._ready_once(process, deadline[process.name]):
                    pending.remove(process)
                    log.info("healthy", extra={"service": process.name})
            time.sleep(0.2)

    @staticmethod
    def _ready_once(process: ManagedProcess, deadline: float) -> bool:
        if not process.alive():
            process.wait_healthy(deadline)  # raises StartFailed with the log tail
        if process.ready is None or process.ready():
            return True
        if time.monotonic() > deadline:
            process.wait_healthy(deadline)  # raises: timed out
        return False

    def failed(self) -> list[str]:
        return [p.name for p in self.processes if not p.alive()]

    def supervise(self, now: float | None = None) -> list[str]:
        """Restart every process that died, each after its own backoff (1 s, doubling to
        `MAX_BACKOFF_S`; back to 1 s once it has run `STABLE_S`). Returns the names started
        again this call. Called about once a second by the supervisor (`make up`)."""
        now = time.monotonic() if now is None else now
        restarted = []
        for process in self.processes:
            record = self.restarts.setdefault(process.name, RestartRecord())
            if process.alive():
                if record.backoff_s > 1.0 and now - record.started_at > STABLE_S:
                    record.backoff_s = 1.0
                continue
            if record.due_at is None:
                record.due_at = now + record.backoff_s
                log.warning(
                    "process exited; restarting",
                    extra={"service": process.name, "after_s": record.backoff_s},
                )
            if now < record.due_at:
                continue
            process.start()
            record.count += 1
            record.started_at, record.due_at = now, None
            record.backoff_s = min(MAX_BACKOFF_S, record.backoff_s * 2)
            restarted.append(process.name)
            log.info("restarted", extra={"service": process.name, "pid": process.pid})
        return restarted

    def stop(self) -> None:
        for process in reversed(self.processes):
            process.stop()
            log.info("stopped", extra={"service": process.name})
        self.processes.clear()

    def describe(self) -> dict[str, object]:
        gateway_port = GATEWAY.resolved_port()
        return {
            "supervisor_pid": os.getpid(),
            "gateway_url": f"http://127.0.0.1:{gateway_port}",
            "logs": str(self.logs),
            "processes": [
                {
                    "name": p.name,
                    "pid": p.pid,
                    "log": str(p.log_path),
                    "restarts": self.restarts[p.name].count if p.name in self.restarts else 0,
                }
                for p in self.processes
            ],
            "env": {k: v for k, v in self.env.items() if k != "PYTHONPATH"},
        }
