"""Batched sampling on the embedded model: latency of n=1 vs n=10 completions of the same
prompt, side by side in one run, over HTTP against the real LLM server process.

The prompt is shaped like CLARA's context-sampling prompt (a few-shot block of about 300
tokens); the n samples share one prefill and decode as one batch.

    .venv/bin/python bench/llm.py [--repeats 5] [--max-tokens 24]
"""

from __future__ import annotations

import argparse
import statistics
import time

import httpx
from _processes import LOG_DIR, start_app

FEW_SHOT = (
    "\n".join(
        f"goal: {goal}\nscene: {scene}\nrobot.{action}\nrobot.done()\n"
        for goal, scene, action in [
            ("heat the soup", "pot, stove, bowl, soup can", "heat(soup)"),
            ("wipe the table", "sponge, table, chair", "wipe(table)"),
            ("give Alice a massage", "Alice, Bob, sofa", "give_massage(Alice)"),
            ("plate the pasta", "plate, pasta, fork", "plate(pasta)"),
            ("pour water into the cup", "cup, bottle, sink", "pour(water)"),
            ("clean the window", "window, cloth, bucket", "clean(window)"),
            ("go to the kitchen", "kitchen, bedroom, hall", "go_to(kitchen)"),
            ("grab the apple", "apple, banana, bowl", "grab(apple)"),
        ]
    )
    * 2
)
PROMPT = (
    "Considering ambiguity of a goal, write the robot's next action.\n\n"
    + FEW_SHOT
    + "goal: bring me something to drink\nscene: cup, bottle, juice, table\nrobot."
)


def timed(client: httpx.Client, url: str, n: int, max_tokens: int, top_p: float) -> float:
    started = time.perf_counter()
    response = client.post(
        f"{url}/v1/completions",
        json={
            "prompt": PROMPT,
            "n": n,
            "max_tokens": max_tokens,
            "temperature": 1.0,
            "top_p": top_p,
        },
    )
    response.raise_for_status()
    assert len(response.json()["choices"]) == n
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--max-tokens", type=int, default=24)
    args = parser.parse_args()
    process, url = start_app("llm", "services.llm.app:create_app", LOG_DIR, timeout_s=300)
    try:
        with httpx.Client(timeout=300, trust_env=False) as client:
            tokens = client.post(
                f"{url}/v1/completions", json={"prompt": PROMPT, "max_tokens": 1}
            ).json()["usage"]["prompt_tokens"]
            print(
                f"prompt of {tokens} tokens, {args.max_tokens} new tokens per sample, "
                f"median of {args.repeats} (after a warm-up)"
            )
            print(f"  {'top_p':<7}{'n=1 s':>9}{'n=10 s':>9}{'ratio':>8}")
            for top_p in (1.0, 0.95):
                timed(client, url, 10, args.max_tokens, top_p)
                one = [timed(client, url, 1, args.max_tokens, top_p) for _ in range(args.repeats)]
                ten = [timed(client, url, 10, args.max_tokens, top_p) for _ in range(args.repeats)]
                m1, m10 = statistics.median(one), statistics.median(ten)
                print(f"  {top_p:<7}{m1:>9.3f}{m10:>9.3f}{m10 / m1:>7.2f}x")
            print("  (target: n=10 <= 1.5x n=1)")
    finally:
        process.stop()


if __name__ == "__main__":
    main()
