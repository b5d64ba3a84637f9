"""`python -m pipelines.vine_eval` (`make eval-vine`): closed-loop success of the flat
policy (and its blind ablation), Chain, Tree, Full and Full + replanning on the seen and
unseen splits of plug insertion and drawer packing (Table 3.1), and Full's success and plan
latency against the per-step expansion width K = 1..5 on unseen plug insertion (Fig. 3.8).

Every method of a cell runs on the same episodes (config round robin over the split, seeds
from pipelines.vine_data.plans.EVALUATION_SEED_BASE up: disjoint from every training seed), so the
rows are paired. `--seeds development` runs the same cells on another block
(DEVELOPMENT_SEED_BASE), where search options and recipes are chosen, so no setting is
picked on the evaluation episodes themselves. Each finished episode is appended to
`<out>/records.jsonl`, so an interrupted run resumes, and runs of one task then the other
add up; `<out>/../vine_eval.json` and the tables are rebuilt from all records of the folder
at the end.

    .venv/bin/python -m pipelines.vine_eval --episodes 45
    .venv/bin/python -m pipelines.vine_eval --episodes 4 --tasks plug_insertion
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import multiprocessing
import os
import sys
import zlib
from pathlib import Path

from pipelines.vine_data.plans import DEVELOPMENT_SEED_BASE, EVALUATION_SEED_BASE
from pipelines.vine_eval.episodes import METHODS, EpisodeSpec, init_worker, run_in_worker
from pipelines.vine_eval.report import write_results
from services.planner.engine.grammar.child_effects import EFFECT_POLICIES
from services.planner.engine.search.plan_selection import SELECTIONS
from sim.core.tasks import load_task

REPO_ROOT = Path(__file__).resolve().parents[2]
CHECKPOINTS = Path(os.environ.get("HRI_CHECKPOINT_DIR", REPO_ROOT / ".cache" / "checkpoints"))
TASKS = ("plug_insertion", "drawer_packing")
SPLITS = ("seen", "unseen")


SEED_BLOCKS = {"evaluation": EVALUATION_SEED_BASE, "development": DEVELOPMENT_SEED_BASE}


def cell_specs(
    task: str,
    split: str,
    episodes: int,
    methods: list[str],
    proposals: int = 3,
    seeds: str = "evaluation",
    fill: bool = True,
    effects: str = "repair",
    draw: int = 0,
    selection: str = "q",
) -> list[EpisodeSpec]:
    configs = sorted(
        c.name
        for c in load_task(task).configs().values()
        if (c.split == "seen") == (split == "seen")
    )
    # a seed block per (task, split), far above the training seeds
    base = SEED_BLOCKS[seeds] + (zlib.crc32(f"{task}/{split}".encode()) % 1000) * 1000
    return [
        EpisodeSpec(
            task,
            split,
            configs[i % len(configs)],
            base + i,
            m,
            proposals=proposals,
            fill=fill,
            effects=effects,
            draw=draw,
            selection=selection,
        )
        for i in range(episodes)
        for m in methods
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=int(os.environ.get("EPISODES", "45")),
        help="episodes per task, split and method (env EPISODES; default 45)",
    )
    parser.add_argument("--tasks", nargs="+", choices=TASKS, default=list(TASKS))
    parser.add_argument("--methods", nargs="+", choices=list(METHODS), default=list(METHODS))
    parser.add_argument(
        "--k-episodes",
        type=int,
        default=None,
        help="episodes per K of the scaling curve (default: --episodes; 0 skips it)",
    )
    parser.add_argument("--k-values", nargs="+", type=int, default=[1, 2, 3, 4, 5])
    parser.add_argument("--out", type=Path, default=REPO_ROOT / "results" / "vine-eval")
    parser.add_argument("--checkpoints", type=Path, default=CHECKPOINTS)
    parser.add_argument(
        "--summary",
        type=Path,
        default=None,
        help="where the summary JSON goes (default: <out>/../vine_eval.json)",
    )
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument(
        "--seeds",
        choices=list(SEED_BLOCKS),
        default="evaluation",
        help="development: another seed block, to choose settings on before evaluating",
    )
    parser.add_argument(
        "--no-fill",
        action="store_true",
        help="the planner's dead ends stay dead ends (SearchParams.fill off)",
    )
    parser.add_argument(
        "--effects",
        choices=list(EFFECT_POLICIES),
        default="repair",
        help="what the planner does with a child missing its edge's effects (SearchParams)",
    )
    parser.add_argument(
        "--selection",
        choices=list(SELECTIONS),
        default="q",
        help="the leaf the planner traces its plan from (SearchParams; keys -select-NAME)",
    )
    parser.add_argument(
        "--draw",
        type=int,
        default=0,
        help="another draw of System 1's noise on the same episodes and plans (keys -draw-N;"
        " give it its own --out, as the tables pool a folder's records per method)",
    )
    args = parser.parse_args(argv)
    if args.draw < 0:
        parser.error("--draw must be >= 0")
    for task in args.tasks:
        for name in {METHODS[m].policy for m in args.methods}:
            if not (args.checkpoints / "controller" / f"{task}-{name}" / "manifest.json").exists():
                raise SystemExit(f"no controller checkpoint {task}-{name}: run `make train`")
    specs = [
        s
        for task in args.tasks
        for split in SPLITS
        for s in cell_specs(
            task,
            split,
            args.episodes,
            args.methods,
            seeds=args.seeds,
            fill=not args.no_fill,
            effects=args.effects,
            draw=args.draw,
            selection=args.selection,
        )
    ]
    k_episodes = args.episodes if args.k_episodes is None else args.k_episodes
    if k_episodes and "plug_insertion" in args.tasks:
        for k in args.k_values:
            specs += [
                s
                for s in cell_specs(
                    "plug_insertion",
                    "unseen",
                    k_episodes,
                    ["full"],
                    proposals=k,
                    seeds=args.seeds,
                    fill=not args.no_fill,
                    effects=args.effects,
                    draw=args.draw,
                    selection=args.selection,
                )
                if k != 3  # K = 3 is the table's own Full row
            ]
    args.out.mkdir(parents=True, exist_ok=True)
    records_path = args.out / "records.jsonl"
    done = set()
    if records_path.exists():
        done = {json.loads(line)["key"] for line in records_path.read_text().splitlines() if line}
    todo = [s for s in specs if s.key not in done]
    print(f"{len(specs)} episodes, {len(specs) - len(todo)} already recorded", flush=True)
    context = multiprocessing.get_context("spawn")  # GL contexts do not survive fork
    with (
        records_path.open("a") as out,
        concurrent.futures.ProcessPoolExecutor(
            args.workers, mp_context=context, initializer=init_worker, initargs=(1,)
        ) as pool,
    ):
        futures = {pool.submit(run_in_worker, s, str(args.checkpoints)): s for s in todo}
        for n, future in enumerate(concurrent.futures.as_completed(futures), 1):
            record = future.result()
            out.write(json.dumps(record) + "\n")
            out.flush()
            print(
                f"[{n}/{len(todo)}] {record['key']}: {record['outcome']} "
                f"({record['execution']}, plan {record['plan_latency_s']} s, "
                f"{record['ticks']} ticks) {record['reason'][:60]}",
                flush=True,
            )
    # every record of the folder: runs of one task, then the other, add up (delete the
    # folder for a fresh evaluation)
    records = [json.loads(line) for line in records_path.read_text().splitlines() if line]
    summary = write_results(records, args.out, args.summary)
    print(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
