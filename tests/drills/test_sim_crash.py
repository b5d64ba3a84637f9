"""Drill: the simulator is killed mid-stream (SIGKILL, no graceful save) and started again;
the session resumes at its checkpoint, the next stream says exactly where, and the episode
log stays whole."""

from __future__ import annotations

from pathlib import Path

import httpx
import numpy as np
import pytest
from websockets.sync.client import connect

from shared import msgpack_numpy
from tests.support.processes import start_app

pytestmark = [pytest.mark.integration, pytest.mark.drill]


def test_a_crash_resumes_at_the_checkpoint_says_so_and_keeps_the_log_whole(
    tmp_path: Path, redis_url: str
) -> None:
    env = {"REDIS_URL": redis_url, "SIM_CHECKPOINT_EVERY_TICKS": "20"}
    first, url = start_app("sim-crash-a", "sim.app:create_app", tmp_path, env)
    try:
        session = httpx.post(f"{url}/sessions", json={"task": "tabletop", "seed": 7}).json()
        stream = url.replace("http", "ws") + f"/sessions/{session['id']}/stream"
        with connect(stream) as ws:
            q = msgpack_numpy.unpackb(ws.recv())["obs"]["qpos"]
            for seq in range(5):  # 5 x 10 ticks: checkpoints at 20 and 40, the crash at 50
                ws.send(msgpack_numpy.packb({"seq": seq, "actions": np.tile([*q, 1.0], (10, 1))}))
                acked = msgpack_numpy.unpackb(ws.recv())
            assert acked["obs"]["tick"] == 50
            assert first.popen is not None
            first.popen.kill()  # no graceful save: a crash
            first.popen.wait(10)
    finally:
        first.stop()
    second, url = start_app("sim-crash-b", "sim.app:create_app", tmp_path, env)
    try:
        stream = url.replace("http", "ws") + f"/sessions/{session['id']}/stream"
        with connect(stream) as ws:
            meta = msgpack_numpy.unpackb(ws.recv())
            # Exactly where it stands: the checkpoint at tick 40, after command 3.
            assert (meta["restored"], meta["tick"], meta["last_seq"]) == (True, 40, 3)
            ws.send(msgpack_numpy.packb({"seq": 4, "actions": np.tile([*q, 1.0], (10, 1))}))
            assert msgpack_numpy.unpackb(ws.recv())["obs"]["tick"] == 50
        with connect(stream) as ws:
            assert msgpack_numpy.unpackb(ws.recv())["restored"] is False
        episode = msgpack_numpy.unpackb(
            httpx.get(f"{url}/sessions/{session['id']}/episode").content
        )
    finally:
        second.stop()
    # Every tick of the episode, the 40 before the crash included, not only the 10 after it.
    assert episode["ticks"] == 50 and episode["action"].shape[0] == 50
