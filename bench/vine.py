"""VINE's planner (System 2): plan latency against the per-step expansion width K (Fig. 3.8;
the search's k), side by side for K = 1..5 in one run, in process on a trained checkpoint
(`make train`), over the root scenes of episodes the checkpoint did not train on (its own
held-out split, from the manifest's seed and fraction). Also how often the plan reaches
<done>, its edges and the backbone's forwards per search; beside it, the same search with
one of its speed-ups off (SETUPS), taking turns on every scene.

    .venv/bin/python bench/vine.py [--task plug_insertion] [--scenes 10] [--iterations 8]

Then System 1's chunk inference p50/p99, System 1 and the flat policy side by side.

Targets (issue #5): K = 4 in <= 1 s on 2 CPU cores; chunk inference p99 <= 20 ms.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import torch
from _processes import LOG_DIR  # noqa: F401  (puts the repository on sys.path)

from services.planner.engine.checkpoint import load_checkpoint
from services.planner.engine.data.dataset import read_transitions, split_episodes
from services.planner.engine.search.tree_search import SearchParams, search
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
    if not (args.data / args.task / "sys2.jsonl").exists():
        # The scenes come from the checkpoint's held-out demonstrations: no datasets, no scenes.
        print(f"vine: no datasets under {args.data} (make data); skipped")
        return
    print(f"machine reference at the start: {machine_reference():.2f} ms")
    if not args.no_plans:
        plan_latency(args)
    if not args.no_chunks:
        chunk_latency(args)
    print(
        f"\nmachine reference at the end: {machine_reference():.2f} ms (the same fixed work on "
        "every run: where it reads higher, the machine was slower, not the code)"
    )


def machine_reference(repeats: int = 7) -> float:
    """Milliseconds for a fixed piece of work shaped like a beam step's feed-forward (24
    rows: 128 -> 512, GELU, 512 -> 128, 200 times), median of `repeats`. Shared machines
    drift (the same search can take a third longer half an hour later), so a latency
    figure is read beside what the machine did with this work."""
    generator = torch.Generator().manual_seed(0)
    x = torch.randn(24, 128, generator=generator)
    up = torch.randn(512, 128, generator=generator)
    down = torch.randn(128, 512, generator=generator)
    times = []
    with torch.inference_mode():
        for _ in range(repeats):
            started = time.perf_counter()
            for _ in range(200):
                torch.nn.functional.linear(torch.nn.functional.gelu(x @ up.T), down)
            times.append((time.perf_counter() - started) * 1000)
    return statistics.median(times)


@dataclass(frozen=True)
class _SearchSetup:
    """One column of the latency table: how the search model and the search are set up."""

    name: str
    drafted: bool = True  # the world model checks the drafter's tokens (drafter.py)
    bounded: bool = True  # beams end at the node's longest consistent edge (decoding.py)
    fill: bool = True  # dead ends filled from the filter (tree_search.py)


# The search as the service runs it first; each other column changes one thing, the search
# before a change that made it faster (decoding token by token; beams running to
# max_edge_tokens, as an earlier search did) or cheaper (without the fill).
SETUPS = (
    _SearchSetup("service"),
    _SearchSetup("token", drafted=False),
    _SearchSetup("unbounded", bounded=False),
    _SearchSetup("beam only", fill=False),
)


class _CountingBackbone:
    """The backbone with a count of its forwards: the number a search's latency is made
    of, which does not vary with the machine's load as its seconds do."""

    def __init__(self, backbone: Any) -> None:
        self._backbone = backbone
        self.forwards = 0

    def forward_planner(self, *args: Any, **kwargs: Any) -> Any:
        self.forwards += 1
        return self._backbone.forward_planner(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._backbone, name)


def plan_latency(args: argparse.Namespace) -> None:
    """Per K, the search as the service runs it beside the same search with one of its
    speed-ups off (SETUPS). The setups take turns on every scene, so a drift of the
    machine's speed within the run reaches every column alike. `same`: scenes where a
    setup's plan and tree nodes equal the service's (token by token and unbounded should:
    they change the cost, not the search)."""
    planner = load_checkpoint(args.checkpoints / f"{args.task}-{args.variant}")
    rows = read_transitions(args.data / args.task / "sys2.jsonl")
    training = planner.manifest["training"]
    _, heldout = split_episodes(rows, training["holdout_fraction"], training["seed"])
    roots = [t for t in heldout if t.step == 0][: args.scenes]
    print(
        f"planner {args.task}/{args.variant}: {len(roots)} held-out root scenes, B={args.beam}, "
        f"T={args.iterations}, {args.threads} threads, a fresh prompt store per search"
    )
    if planner.drafter is None:
        print("  (this checkpoint has no drafter.json: `make train` adds one)")
    columns = "".join(f"{s.name + ' p50':>16}{'fwd':>6}{'same':>5}" for s in SETUPS[1:])
    print(f"  {'K':>2}{'p50 (s)':>9}{'p90 (s)':>9}{'fwd':>6}{'complete':>9}{'edges':>7}{columns}")
    for k in range(1, 6):
        params = SearchParams(beam=args.beam, proposals=k, iterations=args.iterations)
        runs: dict[str, list[tuple[float, int, Any]]] = {s.name: [] for s in SETUPS}
        for root in roots:
            for setup in SETUPS:
                runs[setup.name].append(_timed_search(planner, root, params, setup, args))
        service = runs["service"]
        times = [t for t, _, _ in service]
        p90 = sorted(times)[max(0, int(0.9 * len(times)) - 1)]
        complete = sum(result.complete for _, _, result in service) / len(roots)
        edges = sum(len(result.edges) for _, _, result in service) / len(roots)
        line = (
            f"  {k:>2}{statistics.median(times):>9.2f}{p90:>9.2f}{_mean_forwards(service):>6.0f}"
            f"{complete:>9.2f}{edges:>7.1f}"
        )
        for setup in SETUPS[1:]:
            other = runs[setup.name]
            same = sum(_same(a, b) for (_, _, a), (_, _, b) in zip(service, other, strict=True))
            line += f"{statistics.median(t for t, _, _ in other):>16.2f}"
            line += f"{_mean_forwards(other):>6.0f}{same:>5}"
        print(line)
    print("  (fwd: backbone forwards per search, mean; target: K=4 p50 <= 1 s on 2 CPU cores)")


def _timed_search(
    planner: Any, root: Any, params: SearchParams, setup: _SearchSetup, args: argparse.Namespace
) -> tuple[float, int, Any]:
    model = planner.search_model(grammar=planner.grammar if setup.bounded else None)
    model.drafter = planner.drafter if setup.drafted else None
    counting = _CountingBackbone(model.backbone)
    model.backbone = counting
    started = time.perf_counter()
    result = search(
        model,
        planner.grammar,
        root.instruction,
        root.node,
        variant=args.variant,
        params=replace(params, fill=setup.fill),
    )
    return time.perf_counter() - started, counting.forwards, result


def _mean_forwards(runs: list[tuple[float, int, Any]]) -> float:
    return statistics.mean(forwards for _, forwards, _ in runs)


def _same(a: Any, b: Any) -> bool:
    return a.edges == b.edges and [n.scene for n in a.tree.nodes] == [n.scene for n in b.tree.nodes]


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
