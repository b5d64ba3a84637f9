"""Candidate scoring on the embedded model: latency of one `echo` + `logprobs` +
`max_tokens: 0` request of 6 candidates after a ~250-token system prompt, with the system
prompt's prefix cached by an earlier request vs. a fresh one (nothing to reuse), over HTTP
against the real LLM server process. Printed, never asserted.

Each request is shaped like the persona infuser's: the system prompt, a short situation
that differs per request, then the candidates.

    .venv/bin/python bench/llm_scoring.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import httpx
from _processes import LOG_DIR, start_app

SYSTEM = (
    "You are the social layer of a home robot. People around you are described by what "
    "they do; choose the robot's next gesture so that it is polite, safe and brief. Keep a "
    "respectful distance, never block a doorway, greet people who look at you, and stay "
    "quiet near someone who is reading or on the phone. "
) * 4
CANDIDATES = [" wave", " smile", " nod", " step back", " say hello", " look away"]


def timed(client: httpx.Client, url: str, system: str, situation: int) -> float:
    prefix = f"{system}\nPerson {situation} walks towards you and raises a hand. The robot will"
    started = time.perf_counter()
    response = client.post(
        f"{url}/v1/completions",
        json={
            "prompt": [prefix + c for c in CANDIDATES],
            "echo": True,
            "logprobs": 0,
            "max_tokens": 0,
        },
    )
    response.raise_for_status()
    assert len(response.json()["choices"]) == len(CANDIDATES)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    process, url = start_app("llm", "services.llm.app:create_app", LOG_DIR, timeout_s=300)
    try:
        with httpx.Client(timeout=300, trust_env=False) as client:
            tokens = client.post(
                f"{url}/v1/completions", json={"prompt": SYSTEM, "max_tokens": 1}
            ).json()["usage"]["prompt_tokens"]
            timed(client, url, SYSTEM, 0)  # warm-up; caches the system prompt's prefix
            cached = [timed(client, url, SYSTEM, i + 1) for i in range(args.repeats)]
            # A system prompt no earlier request began with: its first line differs.
            fresh = [
                timed(client, url, f"Session {i}.\n{SYSTEM}", i + 1) for i in range(args.repeats)
            ]
            c, f = statistics.median(cached), statistics.median(fresh)
            print(
                f"{len(CANDIDATES)} candidates after a {tokens}-token system prompt, "
                f"median of {args.repeats} (after a warm-up)"
            )
            print(f"  system prompt cached  {c:>7.3f} s")
            print(f"  nothing cached        {f:>7.3f} s  ({f / c:.1f}x)")
    finally:
        process.stop()


if __name__ == "__main__":
    main()
