"""System 1 alone: each held-out successful demonstration's own plan (its edges and the scene
graphs it passed through), executed closed loop on the demonstration's own seed and config.

Planning cannot be the cause of a failure here, so this isolates System 1: per edge it
records how long the edge ran against the demonstration, and which of the relations of the
demonstrated next node hold in the scene when System 1 declared the edge done (a grasp that
closed on air, an insertion that missed the socket). Held-out means the checkpoint's own
split (every 10th episode), never training episodes.

    python -m services.controller.evaluation.demo_plans --task plug_insertion [--limit 11]
"""

from __future__ import annotations

import argparse
import asyncio
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

from services.controller.engine.checkpoint import LoadedPolicy, load_checkpoint
from services.controller.engine.dataset import (
    demonstration_plan,
    load_demonstrations,
    split_episodes,
)
from services.controller.engine.executor import ExecutionOptions, Executor
from services.controller.engine.local_link import LocalLink
from services.controller.engine.subgoal_text import relation_lines
from shared.settings.base import trained_or_committed
from sim.tasks import load_task


def run_demo_plan(
    policy: LoadedPolicy, episode: dict[str, Any], options: ExecutionOptions
) -> dict[str, Any]:
    task = load_task(episode["task"])
    state = task.reset(int(episode["seed"]), task.config(episode["config"]))
    link = LocalLink(task, state)
    keyframes, subgoals = episode["keyframes"], episode["subgoals"]
    steps = demonstration_plan(episode)
    edges: list[dict[str, Any]] = []
    started = {"tick": 0}

    async def on_event(event: dict[str, Any]) -> None:
        if event["type"] == "edge_started":
            started["tick"] = link.state.tick
        elif event["type"] == "edge_done":
            k = event["index"]
            expected = relation_lines(keyframes[k + 1]["text"])
            held = expected & relation_lines(await link.scene())
            demo = subgoals[k]
            edges.append(
                {
                    "edge": event["edge"],
                    "ticks": link.state.tick - started["tick"],
                    "demo_ticks": demo["end"] - demo["start"],
                    "relations_held": f"{len(held)}/{len(expected)}",
                    "missing": sorted(expected - held),
                }
            )

    executor = Executor(policy, link, replace(options, seed=int(episode["seed"])), on_event)
    report = asyncio.run(executor.run(episode["instruction"], steps))
    return {
        "index": episode["index"],
        "config": episode["config"],
        "seed": episode["seed"],
        "execution": report.status,
        "outcome": link.state.outcome.status,
        "reason": link.state.outcome.reason or report.reason,
        "ticks": link.state.tick,
        "demo_ticks": len(episode["action"]),
        "edges": edges,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="plug_insertion")
    parser.add_argument("--checkpoint", type=Path, default=None)
    parser.add_argument("--data", type=Path, default=Path(".cache/datasets"))
    parser.add_argument("--limit", type=int, default=11)
    parser.add_argument("--kappa", type=float, default=0.5)
    parser.add_argument(
        "--no-verify", action="store_true", help="accept p_done without the scene's say-so"
    )
    parser.add_argument("--noise-scale", type=float, default=0.3, help="sigma0 of the flow")
    parser.add_argument("--execute-steps", type=int, default=8, help="actions run per chunk")
    parser.add_argument("--flow-steps", type=int, default=10, help="Euler steps of the flow")
    parser.add_argument("--config", default=None, help="only episodes of this config")
    parser.add_argument("--out", type=Path, default=None, help="JSONL of the records")
    args = parser.parse_args()
    checkpoint = args.checkpoint or trained_or_committed("controller") / f"{args.task}-subgoal"
    policy = load_checkpoint(checkpoint)
    _, held_out = split_episodes(load_demonstrations(args.data / args.task))
    held_out = [
        e
        for e in held_out
        if e["outcome"]["status"] == "success" and args.config in (None, e["config"])
    ][: args.limit]
    options = ExecutionOptions(
        kappa_done=args.kappa,
        verify_done=not args.no_verify,
        noise_scale=args.noise_scale,
        execute_steps=args.execute_steps,
        flow_steps=args.flow_steps,
    )
    successes = 0
    out = args.out.open("w") if args.out else None
    for episode in held_out:
        record = run_demo_plan(policy, episode, options)
        successes += record["outcome"] == "success"
        line = json.dumps(record)
        print(line, flush=True)
        if out:
            out.write(line + "\n")
    print(f"{checkpoint}: {successes}/{len(held_out)} held-out demonstration plans succeeded")


if __name__ == "__main__":
    main()
