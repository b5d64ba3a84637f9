"""VINE's planner (System 2): plan latency against the per-step expansion width K (Fig. 3.8;
the search's k), side by side for K = 1..5 in one run, in process on a trained checkpoint
(`make train`), over the root scenes of episodes the checkpoint did not train on (its own
held-out split, from the manifest's seed and fraction). Also how often the
plan reaches <done> and whether its first subgoal matches a successful demonstration's.

    .venv/bin/python bench/vine.py [--task plug_insertion] [--scenes 10] [--iterations 8]

Then System 1's chunk inference p50/p99, System 1 and the flat policy side by side.

Targets (issue #5): K = 4 in <= 1 s on 2 CPU cores; chunk inference p99 <= 20 ms.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace
from pathlib import Path

import torch
from _processes import LOG_DIR  # noqa: F401  (puts the repository on sys.path)

from services.planner.engine.checkpoint import load_checkpoint
from services.planner.engine.dataset import read_transitions, split_episodes
from services.planner.engine.tree_search import SearchParams, search
from services.planner.train import CHECKPOINT_DIR, DATA_DIR


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", default="plug_insertion")
    parser.add_argument("--variant", default="full")
    parser.add_argument("--scenes", type=int, default=10)
    parser.add_argument("--beam", type=int, default=3)
    parser.add_argument("--iterations", type=int, default=8)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--checkpoints", type=Path, default=CHECKPOINT_DIR)
    parser.add_argument("--data", type=Path, default=DATA_DIR)
    parser.add_argument("--no-chunks", action="store_true", help="skip System 1's chunk latency")
    parser.add_argument("--chunk-repeats", type=int, default=5)
    parser.add_argument("--no-plans", action="store_true", help="skip the planner's latency")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    if not args.no_plans:
        plan_latency(args)
    if not args.no_chunks:
        chunk_latency(args)


def plan_latency(args: argparse.Namespace) -> None:
    """Per K, the search as the service runs it (the world model's nodes drafted,
    drafter.py; dead ends filled from the filter) beside the same search decoding a token
    per forward, whose plans and trees should be the same (`same`: scenes where they are),
    and beside the search with the LM's beam proposals only (`beam only`: SearchParams.fill
    off, the search before the ninth session)."""
    planner = load_checkpoint(args.checkpoints / f"{args.task}-{args.variant}")
    rows = read_transitions(args.data / args.task / "sys2.jsonl")
    training = planner.manifest["training"]
    _, heldout = split_episodes(rows, training["holdout_fraction"], training["seed"])
    roots = [t for t in heldout if t.step == 0][: args.scenes]
    drafter = planner.drafter
    print(
        f"planner {args.task}/{args.variant}: {len(roots)} held-out root scenes, B={args.beam}, "
        f"T={args.iterations}, {args.threads} threads, a fresh prompt store per search"
    )
    if drafter is None:
        print("  (this checkpoint has no drafter.json: `make train` adds one)")
    print(
        f"  {'K':>2}{'p50 (s)':>10}{'p90 (s)':>10}{'p50 token':>11}{'speed-up':>10}"
        f"{'same':>6}{'complete':>10}{'edges':>8}{'beam only p50':>15}{'complete':>10}"
    )
    for k in range(1, 6):
        params = SearchParams(beam=args.beam, proposals=k, iterations=args.iterations)
        runs = {}
        for name, draft, fill in (
            ("drafted", drafter, True),
            ("token", None, True),
            ("beam only", drafter, False),
        ):
            times, outcomes = [], []
            for root in roots:
                model = planner.search_model()  # as the service does for each request
                model.drafter = draft
                started = time.perf_counter()
                result = search(
                    model,
                    planner.grammar,
                    root.instruction,
                    root.node,
                    variant=args.variant,
                    params=replace(params, fill=fill),
                )
                times.append(time.perf_counter() - started)
                scenes = [n.scene for n in result.tree.nodes]
                outcomes.append((result.edges, scenes, result.complete))
            runs[name] = (times, outcomes)
        times, outcomes = runs["drafted"]
        token_p50 = statistics.median(runs["token"][0])
        same = sum(a == b for a, b in zip(outcomes, runs["token"][1], strict=True))
        p90 = sorted(times)[max(0, int(0.9 * len(times)) - 1)]
        complete = sum(done for _, _, done in outcomes)
        edges = sum(len(e) for e, _, _ in outcomes)
        beam_times, beam_outcomes = runs["beam only"]
        beam_complete = sum(done for _, _, done in beam_outcomes)
        print(
            f"  {k:>2}{statistics.median(times):>10.2f}{p90:>10.2f}{token_p50:>11.2f}"
            f"{token_p50 / statistics.median(times):>9.2f}x{same:>6}"
            f"{complete / len(roots):>10.2f}{edges / len(roots):>8.1f}"
            f"{statistics.median(beam_times):>15.2f}{beam_complete / len(roots):>10.2f}"
        )
    print("  (target: K=4 p50 <= 1 s on 2 CPU cores)")


def chunk_latency(args: argparse.Namespace) -> None:
    """System 1 chunk inference (H x 8, 10 flow steps) on held-out demonstration frames,
    System 1 and the flat policy side by side, one sample and the replanning monitor's four."""

    import numpy as np

    from services.controller.engine.checkpoint import load_checkpoint as load_policy
    from services.controller.engine.dataset import (
        episode_eef,
        frame_state,
        load_demonstrations,
        tracked_targets,
    )
    from services.controller.engine.features import Condition

    root = args.checkpoints.parent / "controller"
    episodes = [e for e in load_demonstrations(args.data / args.task) if e["index"] % 10 == 9]
    frames = []
    for episode in episodes[:10]:
        targets, eef = tracked_targets(episode), episode_eef(episode)
        for k, subgoal in enumerate(episode["subgoals"]):
            t = subgoal["start"]
            condition = Condition(
                episode["instruction"],
                subgoal["label"],
                episode["keyframes"][k]["text"],
                episode["keyframes"][k + 1]["text"],
            )
            frames.append((frame_state(episode, t, targets, t, eef), condition))
    print(
        f"\ncontroller {args.task}: chunk inference on {len(frames)} held-out frames, "
        f"{args.threads} threads"
    )
    print(f"  {'policy':<10}{'samples':>8}{'p50 (ms)':>10}{'p99 (ms)':>10}")
    for name in ("subgoal", "flat"):
        path = root / f"{args.task}-{name}"
        if not (path / "manifest.json").exists():
            print(f"  {name:<10} (no checkpoint: make train)")
            continue
        policy = load_policy(path)
        # the edge's geometry is found once where it starts, as the executor does
        located = [(policy.edge_geometry(c, state).on(state), c) for state, c in frames]
        for samples in (1, 4):
            times = []
            for _ in range(args.chunk_repeats):
                for state, condition in located:
                    started = time.perf_counter()
                    policy.predict(state, condition, samples=samples)
                    times.append((time.perf_counter() - started) * 1000)
            p50, p99 = np.percentile(times, 50), np.percentile(times, 99)
            print(f"  {name:<10}{samples:>8}{p50:>10.2f}{p99:>10.2f}")
    print("  (target: p99 <= 20 ms)")


if __name__ == "__main__":
    main()
