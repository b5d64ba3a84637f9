"""Simulator throughput, side by side in one run: unpaced control ticks/s stepping a task
in-process vs driving the same task over the WebSocket stream (straight to the simulator and
through the gateway), one action per frame and 10-action chunks; render time per frame;
memory per session (RSS growth of the simulator process).

    .venv/bin/python bench/sim.py [--ticks 600]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import httpx
import numpy as np
from _processes import LOG_DIR, start_app
from websockets.sync.client import connect

from shared import msgpack_numpy
from sim.core.tasks import load_task

KEY = "bench-key-0123456789"
TASK, CONFIG = "plug_insertion", "strip3-flap-next-centre"


def in_process(ticks: int) -> float:
    task = load_task(TASK)
    state = task.reset(0, task.config(CONFIG))
    action = np.append(state.arm_target, 0.0)
    started = time.perf_counter()
    for _ in range(ticks):
        state = task.step(state, action)
    return ticks / (time.perf_counter() - started)


def over_stream(base: str, ws_base: str, ticks: int, chunk: int, headers: dict[str, str]) -> float:
    session = httpx.post(
        f"{base}/sessions", headers=headers, json={"task": TASK, "config": CONFIG}
    ).json()
    q = httpx.get(f"{base}/sessions/{session['id']}/state", headers=headers).json()["qpos"]
    actions = np.tile(np.append(q, 0.0), (chunk, 1))
    with connect(
        f"{ws_base}/sessions/{session['id']}/stream",
        additional_headers=list(headers.items()),
        max_size=None,
    ) as ws:
        ws.recv()
        started = time.perf_counter()
        for seq in range(ticks // chunk):
            ws.send(msgpack_numpy.packb({"seq": seq, "actions": actions}))
            ws.recv()
        rate = (ticks // chunk) * chunk / (time.perf_counter() - started)
    httpx.delete(f"{base}/sessions/{session['id']}", headers=headers)
    return rate


def render_ms(base: str, camera: str, width: int, height: int) -> float:
    session = httpx.post(f"{base}/sessions", json={"task": TASK, "config": CONFIG}).json()
    url = f"{base}/sessions/{session['id']}/render"
    params = {"camera": camera, "width": width, "height": height, "format": "jpeg"}
    httpx.get(url, params=params, timeout=60)  # the first render builds the renderer
    started = time.perf_counter()
    for _ in range(10):
        httpx.get(url, params=params, timeout=60)
    httpx.delete(f"{base}/sessions/{session['id']}")
    return (time.perf_counter() - started) / 10 * 1000


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--ticks", type=int, default=600)
    args = parser.parse_args()
    redis_url = os.environ.get("REDIS_URL", "redis://127.0.0.1:6379/15")
    sim, sim_url = start_app("sim", "sim.app:create_app", LOG_DIR, {"REDIS_URL": redis_url})
    gateway, gateway_url = start_app(
        "gateway",
        "gateway.app:create_app",
        LOG_DIR,
        {
            "REDIS_URL": redis_url,
            "HRI_API_KEYS": KEY,
            "HRI_GATEWAY_RATE_LIMIT_PER_S": "1000000",
            "HRI_GATEWAY_RATE_LIMIT_BURST": "1000000",
            "HRI_GATEWAY_UPSTREAMS": json.dumps({"sim": sim_url}),
        },
    )
    auth = {"Authorization": f"Bearer {KEY}"}
    try:
        base = in_process(args.ticks)
        print(f"unpaced control ticks/s ({TASK}, {args.ticks} ticks, 25 physics steps each)")
        print(f"  {'in-process':<28}{base:>8.0f}   100%")
        for label, http_base, ws_base, headers in (
            ("stream, direct", sim_url, sim_url.replace("http", "ws"), {}),
            (
                "stream, via gateway",
                f"{gateway_url}/v1/sim",
                gateway_url.replace("http", "ws") + "/v1/sim",
                auth,
            ),
        ):
            for chunk in (1, 10):
                rate = over_stream(http_base, ws_base, args.ticks, chunk, headers)
                print(f"  {label + f', chunk {chunk}':<28}{rate:>8.0f}   {rate / base:>4.0%}")
        print("  (target: >= 50% of in-process)")
        print("\nrender time per frame (JPEG, through REST)")
        for camera, w, h in (("scene", 224, 224), ("scene", 320, 240), ("wrist", 224, 224)):
            print(f"  {camera} {w}x{h}: {render_ms(sim_url, camera, w, h):.0f} ms")
        pid = sim.pid or 0
        before = rss_mb(pid)
        ids = [
            httpx.post(f"{sim_url}/sessions", json={"task": TASK, "config": CONFIG}).json()["id"]
            for _ in range(10)
        ]
        after = rss_mb(pid)
        print(
            f"\nmemory: {(after - before) / 10:.1f} MB per session "
            f"(simulator RSS {before:.0f} -> {after:.0f} MB for 10 sessions)"
        )
        for session_id in ids:
            httpx.delete(f"{sim_url}/sessions/{session_id}")
    finally:
        gateway.stop()
        sim.stop()


if __name__ == "__main__":
    main()
