"""Gateway overhead, measured side by side in one run.

HTTP: the same small GET sent N times straight to an upstream and through the gateway
(auth, Redis rate limit, request id, proxy), interleaved so both see the same machine state;
the added latency is the difference of the percentiles. WebSocket: binary frames of a
typical action-chunk size echoed straight and through the gateway's proxy, both pipelined
(throughput) and one at a time (round trips).

    .venv/bin/python bench/gateway.py [--requests 3000] [--messages 20000]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import httpx
from _processes import LOG_DIR, start_app
from websockets.sync.client import connect

KEY = "bench-key-0123456789"


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def http_latencies(direct: str, gateway: str, n: int) -> tuple[list[float], list[float]]:
    headers = {"Authorization": f"Bearer {KEY}"}
    d, g = [], []
    with httpx.Client(trust_env=False) as a, httpx.Client(trust_env=False) as b:
        for _ in range(200):  # warm both paths
            a.get(f"{direct}/echo/x")
            b.get(f"{gateway}/v1/echo/echo/x", headers=headers)
        for _ in range(n):
            t = time.perf_counter()
            a.get(f"{direct}/echo/x")
            d.append(time.perf_counter() - t)
            t = time.perf_counter()
            b.get(f"{gateway}/v1/echo/echo/x", headers=headers)
            g.append(time.perf_counter() - t)
    return d, g


def ws_rates(url: str, n: int, headers: list[tuple[str, str]]) -> tuple[float, float]:
    frame = os.urandom(10 * 7 * 4 + 64)  # a 10x7 float32 chunk plus msgpack framing
    with connect(url, additional_headers=headers, max_size=None, compression=None) as ws:
        window = 64
        started = time.perf_counter()
        sent = received = 0
        while received < n:
            while sent < n and sent - received < window:
                ws.send(frame)
                sent += 1
            ws.recv()
            received += 1
        pipelined = n / (time.perf_counter() - started)
        rounds = min(n, 3000)
        started = time.perf_counter()
        for _ in range(rounds):
            ws.send(frame)
            ws.recv()
        round_trips = rounds / (time.perf_counter() - started)
    return pipelined, round_trips


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--requests", type=int, default=3000)
    parser.add_argument("--messages", type=int, default=20000)
    args = parser.parse_args()
    redis_url = os.environ.get("REDIS_URL", "redis://127.0.0.1:6379/15")
    echo, echo_url = start_app("echo", "tests.support.echo_app:create_app", LOG_DIR)
    gateway, gateway_url = start_app(
        "gateway",
        "gateway.app:create_app",
        LOG_DIR,
        {
            "REDIS_URL": redis_url,
            "HRI_API_KEYS": KEY,
            "HRI_LOG_LEVEL": "warning",
            "HRI_GATEWAY_RATE_LIMIT_PER_S": "1000000",
            "HRI_GATEWAY_RATE_LIMIT_BURST": "1000000",
            "HRI_GATEWAY_UPSTREAMS": json.dumps({"echo": echo_url}),
        },
    )
    try:
        d, g = http_latencies(echo_url, gateway_url, args.requests)
        ms = 1000.0
        print(f"HTTP GET, {args.requests} requests each, sequential, keep-alive")
        print(f"  {'':<10}{'p50 ms':>10}{'p99 ms':>10}{'mean ms':>10}")
        for name, v in (("direct", d), ("gateway", g)):
            print(
                f"  {name:<10}{percentile(v, 0.5) * ms:>10.3f}{percentile(v, 0.99) * ms:>10.3f}"
                f"{statistics.mean(v) * ms:>10.3f}"
            )
        print(
            f"  added by the gateway: p50 {(percentile(g, 0.5) - percentile(d, 0.5)) * ms:.3f} ms"
            f", p99 {(percentile(g, 0.99) - percentile(d, 0.99)) * ms:.3f} ms"
            f"  (target: <= 0.5 ms p50)"
        )
        ws_direct = ws_rates(echo_url.replace("http", "ws") + "/ws/echo", args.messages, [])
        ws_gateway = ws_rates(
            gateway_url.replace("http", "ws") + "/v1/echo/ws/echo",
            args.messages,
            [("Authorization", f"Bearer {KEY}")],
        )
        print(f"\nWebSocket echo, {args.messages} binary frames of 344 bytes")
        print(f"  {'':<10}{'pipelined msg/s':>18}{'round trips/s':>16}")
        for name, (p, r) in (("direct", ws_direct), ("gateway", ws_gateway)):
            print(f"  {name:<10}{p:>18,.0f}{r:>16,.0f}")
        print("  (target through the gateway: >= 5,000 msg/s)")
    finally:
        gateway.stop()
        echo.stop()


if __name__ == "__main__":
    main()
