"""System 2 alone: plan scenes it did not train on (no execution) and read the plans.

Scenes are the held-out demonstrations' first scenes (the checkpoint's own split: a fifth
of the seen episodes; the datasets hold seen configs only), or reset scenes of seen and
unseen configs on the development seed block (`DEVELOPMENT_SEED_BASE`). Never
a training episode and never an evaluation seed, so search settings can be chosen here
without touching the closed-loop evaluation. Per split it reports plans complete (ending in
`<done>`), plans whose edges are exactly those of a successful demonstration of the same
config (any episode of the dataset: a plan that a scripted operator carried out to the goal
there; none exist for unseen configs), searches that met a dead end, edges and latency.

    python -m pipelines.planner_probe --task plug_insertion --checkpoint DIR [--no-fill] \
        [--effects repair|fail|prune|off] [--selection q|weakest]
    python -m pipelines.planner_probe --task plug_insertion --checkpoint DIR \
        --scenes development --limit 15
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch

from services.planner.engine.checkpoint import load_checkpoint
from services.planner.engine.data.dataset import read_transitions, split_episodes
from services.planner.engine.grammar.child_effects import EFFECT_POLICIES
from services.planner.engine.search.plan_selection import SELECTIONS
from services.planner.engine.search.tree_search import SearchParams, search
from services.planner.train import DATA_DIR


def _configs(data: Path) -> dict[int, str]:
    out: dict[int, str] = {}
    with data.open() as f:
        for line in f:
            if line.strip():
                row = json.loads(line)
                out[int(row["episode"])] = str(row["config"])
    return out


def successful_plans(data: Path) -> dict[str, set[tuple[str, ...]]]:
    """config -> the edge sequences of its successful demonstrations."""
    configs = _configs(data)
    edges: dict[int, list[tuple[int, str]]] = defaultdict(list)
    good: set[int] = set()
    for t in read_transitions(data):
        edges[t.episode].append((t.step, t.edge))
        if t.succeeded:
            good.add(t.episode)
    out: dict[str, set[tuple[str, ...]]] = defaultdict(set)
    for episode in good:
        out[configs[episode]].add(tuple(e for _, e in sorted(edges[episode])))
    return out


@dataclass(frozen=True)
class Scene:
    split: str
    config: str
    seed: int | None  # a development scene's reset seed (None: a demonstration's s0)
    episode: int | None
    instruction: str
    text: str


def heldout_scenes(checkpoint: Path, data: Path) -> list[Scene]:
    """The first scene of every held-out demonstration of the checkpoint's own split."""
    training = json.loads((checkpoint / "manifest.json").read_text())["training"]
    _, heldout = split_episodes(
        read_transitions(data), training["holdout_fraction"], training["seed"]
    )
    configs = _configs(data)
    firsts = sorted((t for t in heldout if t.step == 0), key=lambda t: (t.split, t.episode))
    return [
        Scene(t.split, configs[t.episode], None, t.episode, t.instruction, t.scene) for t in firsts
    ]


def development_scenes(task: str, per_split: int) -> list[Scene]:
    """Reset scenes of the evaluation's cells on the development seed block (rendered
    segmentation, as the evaluation plans from), seen and unseen configs."""
    from pipelines.vine_eval.__main__ import cell_specs
    from services.controller.engine.local_link import LocalLink
    from sim.core.tasks import load_task

    out = []
    sim_task = load_task(task)
    for split in ("seen", "unseen"):
        for spec in cell_specs(task, split, per_split, ["full"], seeds="development"):
            state = sim_task.reset(spec.seed, sim_task.config(spec.config))
            text = LocalLink(sim_task, state).scene_text("segmentation")
            instruction = state.config.instruction
            out.append(Scene(split, spec.config, spec.seed, None, instruction, text))
    return out


def probe(
    checkpoint: Path,
    scenes: list[Scene],
    params: SearchParams,
    good: dict[str, set[tuple[str, ...]]],
    limit: int | None = None,
) -> list[dict[str, Any]]:
    planner = load_checkpoint(checkpoint)
    per_split: dict[str, int] = defaultdict(int)
    records = []
    for scene in scenes:
        if limit is not None and per_split[scene.split] >= limit:
            continue
        per_split[scene.split] += 1
        began = time.perf_counter()
        result = search(
            planner.search_model(),
            planner.grammar,
            scene.instruction,
            scene.text,
            variant=planner.variant,
            params=params,
        )
        demonstrated = tuple(result.edges) in good.get(scene.config, set())
        records.append(
            {
                "episode": scene.episode,
                "seed": scene.seed,
                "split": scene.split,
                "config": scene.config,
                "edges": result.edges,
                "complete": result.complete,
                "demonstrated": result.complete and demonstrated,
                "dead_ends": sum(n.dead_end for n in result.tree.nodes),
                "filled": sum(e.source == "grammar" for e in result.tree.edges),
                "effects_missed": sum(bool(n.effects_missed) for n in result.tree.nodes),
                "latency_s": round(time.perf_counter() - began, 3),
            }
        )
    return records


def summary(records: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    out = {}
    for split in sorted({r["split"] for r in records}):
        rs = [r for r in records if r["split"] == split]
        out[split] = {
            "episodes": len(rs),
            "complete": sum(r["complete"] for r in rs),
            "demonstrated": sum(r["demonstrated"] for r in rs),
            "with_dead_end": sum(r["dead_ends"] > 0 for r in rs),
            "nodes_missing_effects": sum(r.get("effects_missed", 0) for r in rs),
            "mean_edges": round(sum(len(r["edges"]) for r in rs) / len(rs), 2),
            "mean_latency_s": round(sum(r["latency_s"] for r in rs) / len(rs), 3),
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--task", required=True)
    parser.add_argument("--checkpoint", type=Path, required=True)
    parser.add_argument("--data", type=Path, default=DATA_DIR)
    parser.add_argument("--limit", type=int, default=None, help="episodes per split")
    parser.add_argument(
        "--scenes",
        choices=("heldout", "development"),
        default="heldout",
        help="heldout: the held-out demonstrations' first scenes (seen configs only); "
        "development: reset scenes on the development seeds, seen and unseen (--limit each)",
    )
    parser.add_argument("--beam", type=int, default=SearchParams.beam)
    parser.add_argument("--proposals", type=int, default=SearchParams.proposals)
    parser.add_argument("--iterations", type=int, default=SearchParams.iterations)
    parser.add_argument("--no-fill", action="store_true", help="the LM's beam proposals only")
    parser.add_argument(
        "--effects",
        choices=list(EFFECT_POLICIES),
        default=SearchParams.effects,
        help="what the search does with a child missing its edge's effects (child_effects.py)",
    )
    parser.add_argument(
        "--selection",
        choices=list(SELECTIONS),
        default=SearchParams.selection,
        help="the leaf the plan is traced from (plan_selection.py)",
    )
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", type=Path, default=None, help="write the records (JSON lines)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    params = SearchParams(
        beam=args.beam,
        proposals=args.proposals,
        iterations=args.iterations,
        fill=not args.no_fill,
        effects=args.effects,
        selection=args.selection,
    )
    data = args.data / args.task / "sys2.jsonl"
    if args.scenes == "heldout":
        scenes = heldout_scenes(args.checkpoint, data)
    else:
        scenes = development_scenes(args.task, args.limit or 15)
    records = probe(args.checkpoint, scenes, params, successful_plans(data), args.limit)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text("".join(json.dumps(r) + "\n" for r in records))
    report = {"checkpoint": str(args.checkpoint), "params": asdict(params)}
    print(json.dumps({**report, "splits": summary(records)}, indent=1))


if __name__ == "__main__":
    main()
