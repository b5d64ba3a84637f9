"""Drill: a service of a running platform dies (SIGKILL); the launcher's supervisor starts it
again and the platform answers through the gateway as before, with no one touching it."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import httpx
import pytest

from shared.settings.gateway import DEV_API_KEY
from tests.support.launcher import launcher_env, run_launcher
from tests.support.timing import deadline_s

pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.drill]
AUTH = {"Authorization": f"Bearer {DEV_API_KEY}"}


def _processes(run_dir: Path) -> dict[str, dict]:
    state = json.loads((run_dir / "platform.json").read_text())
    return {p["name"]: p for p in state.get("processes", [])}


def test_a_killed_service_is_restarted_by_the_supervisor(tmp_path: Path) -> None:
    env = launcher_env(tmp_path)
    gateway = f"http://127.0.0.1:{env['HRI_GATEWAY_PORT']}"
    up = run_launcher("up", env)
    try:
        assert up.returncode == 0, up.stdout + up.stderr
        planners = f"{gateway}/v1/planner/planners"
        assert httpx.get(planners, headers=AUTH, timeout=30).status_code == 200
        before = _processes(tmp_path)["planner"]
        os.kill(before["pid"], signal.SIGKILL)
        deadline = time.monotonic() + deadline_s(120)
        after, answered = before, None
        while time.monotonic() < deadline:
            time.sleep(0.5)
            after = _processes(tmp_path).get("planner", before)
            if after["pid"] == before["pid"]:
                continue
            try:
                answered = httpx.get(planners, headers=AUTH, timeout=10)
            except httpx.HTTPError:
                continue
            if answered.status_code == 200:
                break
        assert after["pid"] != before["pid"] and after["restarts"] == 1
        assert answered is not None and answered.status_code == 200, answered
    finally:
        assert run_launcher("down", env).returncode == 0
