"""Drill: Redis goes away under a running simulator and comes back.

A live stream keeps running on the state in memory (its periodic checkpoints are skipped,
not fatal), a request that needs the store answers 503 with Retry-After instead of 500,
and everything works again once Redis is back, with no restart of the service."""

from __future__ import annotations

import json
import time
from pathlib import Path

import httpx
import pytest
import redis
from websockets.sync.client import connect

from tests.drills.conftest import KillableRedis
from tests.support.processes import start_app
from tests.support.timing import deadline_s

pytestmark = [pytest.mark.integration, pytest.mark.drill]


def test_a_stream_outlives_a_redis_outage_and_the_store_recovers(
    killable_redis: KillableRedis, tmp_path: Path
) -> None:
    process, url = start_app(
        "sim-outage",
        "sim.app:create_app",
        tmp_path,
        {"REDIS_URL": killable_redis.url, "SIM_CHECKPOINT_EVERY_TICKS": "5"},
    )
    try:
        created = httpx.post(f"{url}/sessions", json={"task": "plug_insertion"}, timeout=60)
        assert created.status_code == 201, created.text
        session = created.json()["id"]
        qpos = httpx.get(f"{url}/sessions/{session}/state", timeout=30).json()["qpos"]
        stream = url.replace("http", "ws") + f"/sessions/{session}/stream?encoding=json"
        with connect(stream, max_size=None) as ws:
            json.loads(ws.recv())
            ws.send(json.dumps({"seq": 0, "actions": [[*qpos, 0.0]] * 6}))
            assert json.loads(ws.recv())["seq"] == 0
            killable_redis.kill()
            # Past several checkpoint intervals with the store gone: every command answered.
            for seq in range(1, 6):
                ws.send(json.dumps({"seq": seq, "actions": [[*qpos, 0.0]] * 6}))
                reply = json.loads(ws.recv())
                assert reply["type"] == "observation" and reply["seq"] == seq
            refused = httpx.post(f"{url}/sessions", json={"task": "plug_insertion"}, timeout=60)
            assert refused.status_code == 503, refused.text
            assert refused.headers["retry-after"] and "Redis" in refused.json()["detail"]
            ready = httpx.get(f"{url}/readyz", timeout=30)
            assert ready.status_code == 503
            killable_redis.start()
            ws.send(json.dumps({"seq": 6, "actions": [[*qpos, 0.0]] * 6}))
            assert json.loads(ws.recv())["seq"] == 6
        deadline = time.monotonic() + deadline_s(30)
        while time.monotonic() < deadline:
            again = httpx.post(f"{url}/sessions", json={"task": "plug_insertion"}, timeout=60)
            if again.status_code == 201:
                break
            time.sleep(0.5)
        assert again.status_code == 201, again.text
        # The session streamed through the outage kept every tick it acknowledged.
        state = httpx.get(f"{url}/sessions/{session}/state", timeout=30)
        assert state.status_code == 200 and state.json()["tick"] == 42
        # ... and its checkpoints reach the store again (one per 5 ticks here).
        saved = redis.Redis.from_url(killable_redis.url).get(f"hri:sim:session:{session}")
        assert saved is not None and json.loads(saved)["tick"] == 42
    finally:
        process.stop()
