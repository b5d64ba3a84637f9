"""Generate the mixed-quality demonstration datasets (App. B.0.2).

    python -m pipelines.vine_data.generate --task plug_insertion [--episodes 450] [--workers 2]
    python -m pipelines.vine_data.generate --task all
    python -m pipelines.vine_data.generate --task all --noisy   # System 1's noisy extra data

Each episode is recorded to `<out>/<task>/episodes/<index>.msgpack` as it finishes, so an
interrupted run resumes where it stopped. Then D_sys2 (`sys2.jsonl`), D_sys1 (a
LeRobotDataset v3.0 under `lerobot/`) and the per-path report (`report.md`, `report.json`,
`tree_*.png`) are written from all recorded episodes.

`--noisy` records System 1's extra training data instead, under `<out>/<task>/noisy/`:
the same scripts on their own seeds (from 500,000), with DART noise injected into the
executed joint targets while the recorded actions stay the operator's intent. System 2
never reads it (its datasets are the clean, mixed-quality demonstrations above).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import multiprocessing
import os
import sys
from pathlib import Path
from typing import Any

from tqdm import tqdm

from pipelines.vine_data.datasets import write_sys2
from pipelines.vine_data.lerobot_format import export_lerobot
from pipelines.vine_data.plans import (
    DEFAULT_EPISODES,
    NOISY_ACTION_NOISE,
    NOISY_EPISODES,
    NOISY_SEED_BASE,
    DemoPlan,
    plan_demos,
)
from pipelines.vine_data.report import write_report
from shared import msgpack_numpy
from sim.core.tasks import load_task

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_OUT = Path(os.environ.get("HRI_DATA_DIR", REPO_ROOT / ".cache" / "datasets"))


def _record(plan: DemoPlan, boxes: str, staging: str) -> str:
    from pipelines.vine_data.episode import record_episode

    episode = record_episode(plan, boxes)
    target = Path(staging) / f"{plan.index:05d}.msgpack"
    partial = target.with_suffix(".partial")
    partial.write_bytes(msgpack_numpy.packb(episode))
    partial.replace(target)  # atomic: a killed run never leaves a half-written episode
    return str(episode["outcome"]["status"])


def load_episodes(staging: Path) -> list[dict[str, Any]]:
    return [msgpack_numpy.unpackb(p.read_bytes()) for p in sorted(staging.glob("*.msgpack"))]


def generate(
    task: str,
    episodes: int,
    out: Path,
    workers: int,
    boxes: str,
    seed_base: int = 0,
    action_noise: float = 0.0,
) -> list[dict[str, Any]]:
    noisy = action_noise > 0
    root = out / task / "noisy" if noisy else out / task
    staging = root / "episodes"
    staging.mkdir(parents=True, exist_ok=True)
    plans = plan_demos(task, episodes, seed_base, action_noise=action_noise)
    todo = [p for p in plans if not (staging / f"{p.index:05d}.msgpack").exists()]
    bar = tqdm(total=len(plans), initial=len(plans) - len(todo), desc=task, unit="episode")
    if workers <= 1:
        for plan in todo:
            _record(plan, boxes, str(staging))
            bar.update()
    else:
        context = multiprocessing.get_context("spawn")  # GL contexts do not survive fork
        with concurrent.futures.ProcessPoolExecutor(workers, mp_context=context) as pool:
            futures = [pool.submit(_record, p, boxes, str(staging)) for p in todo]
            for future in concurrent.futures.as_completed(futures):
                future.result()
                bar.update()
    bar.close()
    recorded = [e for e in load_episodes(staging) if e["index"] < len(plans)]
    if not noisy:
        write_sys2(root / "sys2.jsonl", recorded)
        export_lerobot(root / "lerobot", recorded, load_task(task).robot.action_names)
    write_report(root, recorded)
    return recorded


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", required=True, choices=[*DEFAULT_EPISODES, "all"])
    parser.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="episodes per task (default: the seed's 450 / 240)",
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument(
        "--boxes",
        choices=["segmentation", "projection"],
        default="segmentation",
        help="scene-graph boxes at keyframes",
    )
    parser.add_argument(
        "--noisy",
        action="store_true",
        help=f"System 1's noise-injected demonstrations ({NOISY_ACTION_NOISE} rad, seeds from "
        f"{NOISY_SEED_BASE}) under <out>/<task>/noisy/",
    )
    args = parser.parse_args(argv)
    tasks = list(DEFAULT_EPISODES) if args.task == "all" else [args.task]
    for task in tasks:
        if args.noisy:
            count = args.episodes or NOISY_EPISODES[task]
            noise, seed_base = NOISY_ACTION_NOISE, NOISY_SEED_BASE
        else:
            count, noise, seed_base = args.episodes or DEFAULT_EPISODES[task], 0.0, 0
        episodes = generate(
            task, count, args.out, args.workers, args.boxes, seed_base, action_noise=noise
        )
        successes = sum(e["outcome"]["status"] == "success" for e in episodes)
        written = "noisy/ (report.md)" if args.noisy else "(report.md, sys2.jsonl, lerobot/)"
        print(
            f"{task}: {len(episodes)} episodes, {successes} successes -> "
            f"{args.out / task} {written}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
