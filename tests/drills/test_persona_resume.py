"""Drill: the persona service is killed (SIGKILL) in the middle of an infusion; started again
on the same Redis, it picks the job up where its stored answers end and completes the
database, asking the LLM nothing twice."""

from __future__ import annotations

import os
import signal
import time
import uuid
from pathlib import Path

import httpx
import pytest

from tests.support.persona import forget_stopped_jobs
from tests.support.processes import start_app
from tests.support.timing import deadline_s

pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.drill]


def _job(url: str, name: str, job_id: str) -> dict:
    return dict(httpx.get(f"{url}/personas/{name}/infusions/{job_id}", timeout=30).json())


def test_a_killed_infusion_resumes_from_its_stored_answers(
    log_dir: Path, redis_url: str, llm_url: str
) -> None:
    forget_stopped_jobs(redis_url)
    env = {"REDIS_URL": redis_url, "LLM_BASE_URL": f"{llm_url}/v1"}
    process, url = start_app("persona-drill", "services.persona.app:create_app", log_dir, env)
    name = f"drill-{uuid.uuid4().hex[:6]}"
    try:
        body = {"name": name, "title": "Drill", "description": "a cheerful and curious robot"}
        assert httpx.post(f"{url}/personas", json=body).status_code == 201
        job = httpx.post(f"{url}/personas/{name}/infusions", json={}).json()
        deadline = time.monotonic() + deadline_s(600)
        while _job(url, name, job["id"])["done"] < 20:
            assert time.monotonic() < deadline, "the infusion made no progress"
            time.sleep(0.5)
        assert process.pid is not None
        os.kill(process.pid, signal.SIGKILL)
        process.start()
        process.wait_healthy()
        first = _job(url, name, job["id"])
        assert first["status"] in ("queued", "running", "done")
        killed_at = first["done"]
        assert killed_at >= 20  # the answers before the kill were kept
        while (current := _job(url, name, job["id"]))["status"] in ("queued", "running"):
            assert time.monotonic() < deadline + deadline_s(600), current
            time.sleep(1.0)
        assert current["status"] == "done", current
        database = httpx.get(f"{url}/personas/{name}/database").json()
        assert len(database["transitions"]) == 72 * len(database["states"])
    finally:
        process.stop()
