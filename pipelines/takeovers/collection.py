"""`python -m pipelines.takeovers`: System 1's rollouts on training demonstrations'
plans, taken over by the scripted operator (takeover.py), recorded as extra training
demonstrations for the next System 1 (and the flat policy, so both learn from the same data).

    .venv/bin/python -m pipelines.takeovers --task plug_insertion \
        --checkpoint .cache/checkpoints/controller-round0/plug_insertion-subgoal

Written to `<data>/<task>/takeover/episodes/<index>.msgpack` as each finishes (a takeover
with nothing to record leaves a `.none` marker), so an interrupted run resumes; the folder's
`manifest.json` names the checkpoint that drove the rollouts and the takeover version, and
a different checkpoint or version starts the folder afresh. Sources are the successful
training demonstrations (never the held-out tenth); the flow's seeds are
TAKEOVER_SEED_BASE + index, disjoint from evaluation.
"""

from __future__ import annotations

import argparse
import collections
import hashlib
import json
import os
import shlex
import shutil
import sys
import time
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from pipelines.takeovers.takeover import record_takeover
from pipelines.vine_data.plans import DemoPlan
from services.controller.engine.checkpoint import LoadedPolicy, load_checkpoint
from services.controller.engine.dataset import load_demonstrations, split_episodes
from services.controller.engine.executor import ExecutionOptions
from shared import msgpack_numpy

REPO_ROOT = Path(__file__).resolve().parents[2]
DATA_DIR = Path(os.environ.get("HRI_DATA_DIR", REPO_ROOT / ".cache" / "datasets"))
TAKEOVER_SEED_BASE = 700_000
# What the operator does when it takes over; a folder recorded by another version starts
# afresh. 2: a placement already under way is finished, not lifted and begun again.
TAKEOVER_VERSION = 2
DEFAULT_TAKEOVERS = {"plug_insertion": 240, "drawer_packing": 160}


def _checkpoint_id(checkpoint: Path) -> str:
    digest = hashlib.sha256()
    for name in ("manifest.json", "model.safetensors"):
        digest.update((checkpoint / name).read_bytes())
    return digest.hexdigest()[:16]


@cache
def _policy(checkpoint: str) -> LoadedPolicy:
    return load_checkpoint(Path(checkpoint))


def _sources(data: Path, task: str) -> list[dict[str, Any]]:
    train, _ = split_episodes(load_demonstrations(data / task))
    return [e for e in train if e["outcome"]["status"] == "success"]


def _collect_one(checkpoint: str, source: dict[str, Any], index: int, staging: str) -> str:
    torch.set_num_threads(1)
    plan = DemoPlan(
        int(source["index"]),
        source["task"],
        source["config"],
        tuple(source["path"]),
        int(source["seed"]),
        int(source["operator"]),
    )
    record = record_takeover(
        _policy(checkpoint),
        source,
        index,
        np.random.default_rng([TAKEOVER_SEED_BASE, index]),
        ExecutionOptions(seed=TAKEOVER_SEED_BASE + index),
        plan.style(),
    )
    target = Path(staging) / f"{index:05d}.msgpack"
    if record is None:
        target.with_suffix(".none").touch()
        return "nothing to take over"
    partial = target.with_suffix(".partial")
    partial.write_bytes(msgpack_numpy.packb(record))
    partial.replace(target)  # atomic: a killed run never leaves a half-written episode
    return f"{record['outcome']['status']} (edge {record['takeover']['edge_index']})"


def collect(
    task: str, checkpoint: Path, count: int, data: Path, workers: int = 1
) -> dict[str, Any]:
    root = data / task / "takeover"
    staging = root / "episodes"
    manifest_path = root / "manifest.json"
    checkpoint_id = _checkpoint_id(checkpoint)
    if manifest_path.exists():
        previous = json.loads(manifest_path.read_text())
        same = (previous.get("checkpoint_id"), previous.get("version"))
        if same != (checkpoint_id, TAKEOVER_VERSION):  # another policy's rollouts, or recipe
            shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True, exist_ok=True)
    sources = _sources(data, task)
    todo = [
        i
        for i in range(count)
        if not (staging / f"{i:05d}.msgpack").exists() and not (staging / f"{i:05d}.none").exists()
    ]
    manifest = {
        "task": task,
        "checkpoint": str(checkpoint),
        "checkpoint_id": checkpoint_id,
        "version": TAKEOVER_VERSION,
        "takeovers": count,
        "sources": len(sources),
        "command": shlex.join(
            [Path(sys.executable).name, "-m", "pipelines.takeovers", *sys.argv[1:]]
        ),
    }
    manifest_path.write_text(json.dumps(manifest, indent=2) + "\n")
    started = time.perf_counter()
    outcomes: collections.Counter[str] = collections.Counter()
    bar = tqdm(total=count, initial=count - len(todo), desc=f"{task} takeovers", unit="episode")
    jobs = [(str(checkpoint), sources[i % len(sources)], i, str(staging)) for i in todo]
    if workers <= 1:
        for job in jobs:
            outcomes[_collect_one(*job)] += 1
            bar.update()
    else:
        import concurrent.futures
        import multiprocessing

        context = multiprocessing.get_context("spawn")  # GL contexts do not survive fork
        with concurrent.futures.ProcessPoolExecutor(workers, mp_context=context) as pool:
            for future in concurrent.futures.as_completed(
                [pool.submit(_collect_one, *job) for job in jobs]
            ):
                outcomes[future.result()] += 1
                bar.update()
    bar.close()
    recorded = load_demonstrations(root) if any(staging.glob("*.msgpack")) else []
    summary = {
        **manifest,
        "recorded": len(recorded),
        "successes": sum(e["outcome"]["status"] == "success" for e in recorded),
        "frames_of_successes": sum(
            len(e["action"]) for e in recorded if e["outcome"]["status"] == "success"
        ),
        "seconds_this_run": round(time.perf_counter() - started, 1),
        "this_run": dict(outcomes),
    }
    manifest_path.write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", required=True, choices=sorted(DEFAULT_TAKEOVERS))
    parser.add_argument("--checkpoint", type=Path, required=True, help="System 1 to roll out")
    parser.add_argument("--episodes", type=int, default=None, help="takeovers to draw")
    parser.add_argument("--data", type=Path, default=DATA_DIR)
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    count = args.episodes or DEFAULT_TAKEOVERS[args.task]
    summary = collect(args.task, args.checkpoint, count, args.data, args.workers)
    print(
        f"{args.task}: {summary['recorded']} takeovers recorded, {summary['successes']} "
        f"successful ({summary['frames_of_successes']} frames) -> {args.data / args.task}"
        f"/takeover ({summary['seconds_this_run']} s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
