"""VINE's planner (System 2): plan latency against the per-step expansion width K (Fig. 3.8;
the search's k), side by side for K = 1..5 in one run, in process on a trained checkpoint
(`make train`), over the root scenes of episodes the checkpoint did not train on (its own
held-out split, from the manifest's seed and fraction). Also how often the
plan reaches <done> and whether its first subgoal matches a successful demonstration's.

    .venv/bin/python bench/vine.py [--task plug_insertion] [--scenes 10] [--iterations 8]

Target (issue #5): K = 4 in <= 1 s on 2 CPU cores. Chunk inference of System 1 (the
controller) joins this script with the controller.
"""

from __future__ import annotations

import argparse
import statistics
import time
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
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    planner = load_checkpoint(args.checkpoints / f"{args.task}-{args.variant}")
    rows = read_transitions(args.data / args.task / "sys2.jsonl")
    training = planner.manifest["training"]
    _, heldout = split_episodes(rows, training["holdout_fraction"], training["seed"])
    roots = [t for t in heldout if t.step == 0][: args.scenes]
    good_first = {(t.scene, t.edge) for t in rows if t.step == 0 and t.succeeded}
    model = planner.search_model()
    print(
        f"planner {args.task}/{args.variant}: {len(roots)} held-out root scenes, B={args.beam}, "
        f"T={args.iterations}, {args.threads} threads"
    )
    print(f"  {'K':>2}{'p50 (s)':>10}{'p90 (s)':>10}{'complete':>10}{'first ok':>10}")
    for k in range(1, 6):
        params = SearchParams(beam=args.beam, proposals=k, iterations=args.iterations)
        times, complete, first_ok = [], 0, 0
        for root in roots:
            started = time.perf_counter()
            result = search(
                model,
                planner.grammar,
                root.instruction,
                root.node,
                variant=args.variant,
                params=params,
            )
            times.append(time.perf_counter() - started)
            complete += result.complete
            first_ok += bool(result.edges) and (root.scene, result.edges[0]) in good_first
        p90 = sorted(times)[max(0, int(0.9 * len(times)) - 1)]
        print(
            f"  {k:>2}{statistics.median(times):>10.2f}{p90:>10.2f}"
            f"{complete / len(roots):>10.2f}{first_ok / len(roots):>10.2f}"
        )
    print("  (target: K=4 p50 <= 1 s on 2 CPU cores)")


if __name__ == "__main__":
    main()
