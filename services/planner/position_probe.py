"""How far the world model writes an edge's object from where it went: on the checkpoint's
own held-out transitions (those that did not fail), the first argument's predicted centre
in the child against the recorded one. System 1 aims at that centre (docs/controller.md),
so a plan can be right in its edges and still be carried out wrong.

    python -m services.planner.position_probe --task plug_insertion --checkpoint DIR [--limit 120]
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import torch

from services.controller.engine.subgoal_text import node_centers
from services.planner.engine.checkpoint import load_checkpoint
from services.planner.engine.dataset import read_transitions, split_episodes
from services.planner.engine.subgoal_grammar import parse_edge
from services.planner.train import DATA_DIR


def position_errors(checkpoint: Path, data: Path, limit: int) -> dict[str, list[int]]:
    """verb -> the largest per-axis pixel error of each held-out child's first argument."""
    training = json.loads((checkpoint / "manifest.json").read_text())["training"]
    _, heldout = split_episodes(
        read_transitions(data), training["holdout_fraction"], training["seed"]
    )
    kept = [t for t in heldout if t.outcome != "failure"][:limit]
    predicted = (
        load_checkpoint(checkpoint)
        .search_model()
        .predict_nodes([(t.context, t.node, t.edge) for t in kept])
    )
    errors: dict[str, list[int]] = {}
    for t, child in zip(kept, predicted, strict=True):
        parsed = parse_edge(t.edge)
        if parsed is None or not parsed[1]:
            continue
        verb, args = parsed
        wrote, went = node_centers(child).get(args[0]), node_centers(t.next_node).get(args[0])
        if wrote is not None and went is not None:
            error = max(abs(wrote[0] - went[0]), abs(wrote[1] - went[1]))
            errors.setdefault(verb, []).append(error)
    return errors


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", required=True)
    parser.add_argument("--checkpoint", type=Path, required=True)
    parser.add_argument("--data", type=Path, default=DATA_DIR)
    parser.add_argument("--limit", type=int, default=120, help="held-out transitions")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    errors = position_errors(args.checkpoint, args.data / args.task / "sys2.jsonl", args.limit)
    report = {
        verb: {
            "children": len(e),
            "median_px": statistics.median(e),
            "within_1px": sum(x <= 1 for x in e),
            "mean_px": round(sum(e) / len(e), 2),
        }
        for verb, e in sorted(errors.items())
    }
    print(json.dumps({"checkpoint": str(args.checkpoint), "verbs": report}, indent=1))


if __name__ == "__main__":
    main()
