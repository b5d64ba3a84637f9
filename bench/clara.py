"""CLARA's decision latency with H=1 (no context sampling) vs H=10 samples, side by side in
one run, over HTTP against the real CLARA and LLM server processes on the embedded model.
The H samples go to the LLM as one batched request, so H=10 should cost little more than 1.

    .venv/bin/python bench/clara.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import httpx
from _processes import LOG_DIR, start_app

SCENE = {"objects": ["red block", "blue block", "yellow block", "green bowl", "blue bowl"]}
COMMANDS = [
    ("clear", "put the red block in the green bowl"),
    ("ambiguous", "put the block in the bowl"),
]


def decide(url: str, goal: str, samples: int, seed: int) -> tuple[float, dict]:
    started = time.perf_counter()
    response = httpx.post(
        f"{url}/classify",
        timeout=300,
        json={
            "goal": goal,
            "scene": SCENE,
            "robot": "tabletop",
            "samples": samples,
            "seed": seed,
            "session": False,
        },
    )
    response.raise_for_status()
    return time.perf_counter() - started, response.json()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    redis_url = os.environ.get("REDIS_URL", "redis://127.0.0.1:6379/15")
    llm, llm_url = start_app("llm", "services.llm.app:create_app", LOG_DIR, timeout_s=300)
    clara, clara_url = start_app(
        "clara",
        "services.clara.app:create_app",
        LOG_DIR,
        {"REDIS_URL": redis_url, "LLM_BASE_URL": f"{llm_url}/v1"},
    )
    try:
        decide(clara_url, COMMANDS[0][1], 10, 99)  # warm-up
        print(f"decision latency, median of {args.repeats} (s): tabletop robot, 5-object scene")
        print(f"  {'command':<44}{'H=1':>7}{'H=10':>7}{'ratio':>8}  labels (H=1 / H=10)")
        for kind, goal in COMMANDS:
            rows = {}
            for h in (1, 10):
                runs = [decide(clara_url, goal, h, seed) for seed in range(args.repeats)]
                rows[h] = (statistics.median(t for t, _ in runs), runs[-1][1]["label"])
            print(
                f"  {kind + ': ' + goal:<44}{rows[1][0]:>7.2f}{rows[10][0]:>7.2f}"
                f"{rows[10][0] / rows[1][0]:>7.2f}x  {rows[1][1]} / {rows[10][1]}"
            )
        print("  (targets: H=10 <= 1.5x H=1; <= 3 s absolute on 2 cores)")
    finally:
        clara.stop()
        llm.stop()


if __name__ == "__main__":
    main()
