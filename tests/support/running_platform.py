"""The whole platform for end-to-end tests, started by the launcher's own `Platform` (every
service in the registry, then the gateway) on free ports, with a key of its own and the
committed models alone (models/vine, models/persona, models/motionlm; the checkpoint
folders `make train` writes are pointed at an empty one).

The launcher's start-up deadlines are made for an idle machine; here each is stretched to
`deadline_s(STARTUP_BASE_S)`, and the services' own deadlines (the gateway's upstream read,
CLARA's decision, a motion generation's budget) by the same `HRI_TEST_TIME_SCALE`, so a
loaded machine passes where a fast one does. The processes
inherit this process's niceness (`nice -n 19 pytest ...` keeps them out of the way).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import pytest

from shared.registry import GATEWAY, SERVICES
from tests.support.processes import free_port, redis_answers, test_redis_url
from tests.support.timing import deadline_s
from tools.launcher.platform import Platform
from tools.launcher.processes import ManagedProcess

STARTUP_BASE_S = 600.0  # per process; the LLM's first start converts its weights too


class _StretchedPlatform(Platform):
    def _launch(self, group: list[ManagedProcess]) -> None:
        for process in group:
            process.startup_timeout_s = deadline_s(max(process.startup_timeout_s, STARTUP_BASE_S))
        super()._launch(group)


@dataclass
class RunningPlatform:
    gateway_url: str
    key: str
    logs: Path
    platform: Platform

    def pids(self) -> list[int]:
        return [p.pid for p in self.platform.processes if p.pid is not None]

    def stop(self) -> None:
        self.platform.stop()


def _environment(run_dir: Path, key: str, empty: Path, redis_url: str | None) -> dict[str, str]:
    env = {
        "HRI_RUN_DIR": str(run_dir),
        "HRI_API_KEYS": key,
        "HRI_LOG_LEVEL": "warning",
        GATEWAY.port_env: str(free_port()),
        **{spec.port_env: str(free_port()) for spec in SERVICES.values()},
        "HRI_REDIS_PORT": str(free_port()),
        # The committed models only: nothing a local `make train` left in .cache/.
        "PLANNER_CHECKPOINT_DIR": str(empty),
        "CONTROLLER_CHECKPOINT_DIR": str(empty),
        "MOTIONLM_CHECKPOINT_DIR": str(empty),
        # One thread per model: the machine is shared with the browser and the others.
        "LLM_SERVER_TORCH_THREADS": "1",
        "PLANNER_TORCH_THREADS": "1",
        "MOTIONLM_TORCH_THREADS": "1",
        "PLANNER_SCENE_GRAPH_BOXES": "projection",
        # The services' own deadlines, stretched as the tests' are (the defaults' bases).
        "HRI_GATEWAY_UPSTREAM_TIMEOUT_S": str(deadline_s(120)),
        "CLARA_LLM_TIMEOUT_S": str(deadline_s(45)),
        "CLARA_DECISION_TIMEOUT_S": str(deadline_s(100)),
        "MOTIONLM_GENERATION_BUDGET_S": str(min(3600.0, deadline_s(180))),
    }
    if redis_url:
        env["REDIS_URL"] = redis_url
    return env


def start_platform(run_dir: Path, key: str) -> RunningPlatform:
    """Every service and the gateway, healthy before it returns. The test Redis
    (`HRI_TEST_REDIS_URL`) when it answers, otherwise the launcher's embedded one."""
    empty = run_dir / "no-trained-checkpoints"
    empty.mkdir(parents=True, exist_ok=True)
    url = test_redis_url()
    env = _environment(run_dir, key, empty, url if redis_answers(url) else None)
    platform = _StretchedPlatform(run_dir)
    # The launcher reads its ports and settings from the environment while it starts the
    # processes (each takes a copy); the test process's own is restored right after.
    with pytest.MonkeyPatch.context() as patch:
        for name in ("REDIS_URL", "LLM_BASE_URL"):
            patch.delenv(name, raising=False)
        for name, value in env.items():
            patch.setenv(name, value)
        platform.start()
    gateway = f"http://127.0.0.1:{env[GATEWAY.port_env]}"
    return RunningPlatform(gateway, key, platform.logs, platform)


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except OSError:
        return False
    return True
