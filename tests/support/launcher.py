"""Run `python -m tools.launcher <command>` as a user does, on free ports and a run
directory of the test's own."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from shared.registry import SERVICES
from tests.support.processes import REPO_ROOT, free_port
from tests.support.timing import deadline_s


def launcher_env(run_dir: Path, **extra: str) -> dict[str, str]:
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("REDIS_URL", "HRI_API_KEYS", "LLM_BASE_URL")
    }
    env.update(
        {
            "HRI_RUN_DIR": str(run_dir),
            "HRI_GATEWAY_PORT": str(free_port()),
            **{spec.port_env: str(free_port()) for spec in SERVICES.values()},
            "HRI_REDIS_PORT": str(free_port()),
            "PYTHONPATH": str(REPO_ROOT),
            **extra,
        }
    )
    return env


def run_launcher(command: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "tools.launcher", command],
        env=env,
        capture_output=True,
        text=True,
        timeout=deadline_s(300),
        cwd=REPO_ROOT,
    )
