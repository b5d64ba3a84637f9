"""Drill: fuzzed frames against a real simulator's action stream. Every frame is either
answered or closes its socket with a documented code and a reason (1003, 1007, 1008, 1009),
never an internal error (1011); the process stays healthy and the session usable. Then an
oversized render, refused alone (503 for the good one only where no GL backend exists)."""

from __future__ import annotations

import json
import random
from pathlib import Path

import httpx
import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from shared import msgpack_numpy
from tests.support.processes import start_app

pytestmark = [pytest.mark.integration, pytest.mark.drill]
DOCUMENTED = {1003, 1007, 1008, 1009}


def _frames(rng: random.Random, qpos: list[float]) -> list[bytes | str]:
    good = [*qpos, 0.0]
    values: list[object] = [
        0,
        -1,
        2**53,
        2**64,
        1e308,
        float("nan"),
        True,
        None,
        "x" * 50,
        [],
        {},
        [[1.0] * 3],
    ]
    frames: list[bytes | str] = [b"", "", b"\x00", b"\xc1", "null", "[]", "{", "\u0000"]
    for _ in range(40):
        frame: dict[str, object] = {"seq": rng.choice(values)}
        frame[rng.choice(["action", "actions", "render", "extra"])] = rng.choice(
            [*values, good, [good] * rng.randint(0, 70)]
        )
        text = json.dumps(frame, allow_nan=True)
        if rng.random() < 0.5:
            frames.append(text if rng.random() < 0.5 else text.encode())
            continue
        try:
            frames.append(msgpack_numpy.packb(frame))
        except (TypeError, OverflowError):  # past what msgpack carries: send it as JSON
            frames.append(text)
    frames.append(bytes(rng.getrandbits(8) for _ in range(64)))
    frames.append(
        msgpack_numpy.packb(
            {"seq": 1, "actions": {"__ndarray__": True, "data": b"", "dtype": "|O", "shape": [3]}}
        )
    )
    return frames


def test_fuzzed_frames_close_with_documented_codes_only(tmp_path: Path, redis_url: str) -> None:
    process, url = start_app("sim-fuzz", "sim.app:create_app", tmp_path, {"REDIS_URL": redis_url})
    try:
        session = httpx.post(f"{url}/sessions", json={"task": "tabletop"}, timeout=60).json()
        stream = url.replace("http", "ws") + f"/sessions/{session['id']}/stream"
        qpos = httpx.get(f"{url}/sessions/{session['id']}/state", timeout=30).json()["qpos"]
        codes = []
        for frame in _frames(random.Random(7), qpos):
            encoding = "json" if isinstance(frame, str) else "msgpack"
            with connect(f"{stream}?encoding={encoding}", max_size=None) as ws:
                ws.recv()
                ws.send(frame)
                try:
                    ws.recv(timeout=10)
                    codes.append(1000)  # answered: a valid command
                except ConnectionClosed as closed:
                    assert closed.rcvd is not None and closed.rcvd.reason, frame
                    codes.append(closed.rcvd.code)
        assert set(codes) <= DOCUMENTED | {1000}, sorted(set(codes))
        assert httpx.get(f"{url}/healthz", timeout=10).status_code == 200
        # An oversized render is refused alone: rendering goes on for everyone after it.
        render = f"{url}/sessions/{session['id']}/render"
        refused = httpx.get(f"{render}?width=320&height=481", timeout=30)
        assert refused.status_code == 422
        assert httpx.get(f"{render}?width=96&height=72", timeout=30).status_code in (200, 503)
        with connect(f"{stream}?encoding=msgpack") as ws:
            last_seq = msgpack_numpy.unpackb(ws.recv())["last_seq"]
            command = {"seq": last_seq + 1, "action": np.array([*qpos, 0.0])}
            ws.send(msgpack_numpy.packb(command))
            assert msgpack_numpy.unpackb(ws.recv())["type"] == "observation"
    finally:
        process.stop()
