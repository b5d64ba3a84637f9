"""`python -m services.controller.train`: train System 1 (conditioning on the subgoal), the
flat baseline (the instruction and the scene it starts in, no subgoals) and its blind
ablation (the instruction only) for every task on the successful demonstrations of `make
data`, one checkpoint folder per (task, policy), with held-out metrics. All three have the
same network and training budget. Finished checkpoints are kept (delete the folder to
retrain).

    .venv/bin/python -m services.controller.train                  # every task and policy
    .venv/bin/python -m services.controller.train --task plug_insertion --policy subgoal
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import torch

from services.controller.engine.checkpoint import save_checkpoint
from services.controller.engine.dataset import (
    build_frames,
    fit_goal_planes,
    fit_goal_shifts,
    load_demonstrations,
    split_episodes,
)
from services.controller.engine.features import FeatureSpec
from services.controller.engine.policy import PolicyConfig
from services.controller.engine.training import PRECISIONS, TrainingConfig, train_policy
from shared.cpu_features import resolve_precision

REPO_ROOT = Path(__file__).resolve().parents[2]
DATA_DIR = Path(os.environ.get("HRI_DATA_DIR", REPO_ROOT / ".cache" / "datasets"))
CHECKPOINT_DIR = (
    Path(os.environ.get("HRI_CHECKPOINT_DIR", REPO_ROOT / ".cache" / "checkpoints")) / "controller"
)
TASKS = ("plug_insertion", "drawer_packing")
POLICIES = {
    "subgoal": "System 1 (edge + next node)",
    "flat": "flat baseline (instruction + the start scene's fixtures and objects)",
    "flat_blind": "ablation: the flat policy blind to the scene (instruction only)",
}
# Each policy's features (FeatureSpec fields beyond the defaults)
FEATURES: dict[str, dict[str, Any]] = {
    "subgoal": {"conditioning": "subgoal"},
    "flat": {"conditioning": "scene", "scene_points": 6},
    "flat_blind": {"conditioning": "instruction"},
}


def feature_spec(
    policy_name: str,
    train_episodes: list[dict[str, Any]],
    *,
    fine_offsets: bool = True,
    goal_shifts: bool = True,
    goal_planes: bool = False,
    progress_cap: int | None = None,
) -> FeatureSpec:
    """The features of `policy_name` (FEATURES), with System 1's goal shifts fitted on its
    training episodes (FeatureSpec.goal_shifts), with `goal_planes` on per-verb planes
    fitted there too (FeatureSpec.goal_planes)."""
    spec = FeatureSpec(**FEATURES[policy_name], fine_offsets=fine_offsets)
    if progress_cap is not None:
        spec = replace(spec, progress_cap=progress_cap)
    if goal_shifts and spec.conditioning == "subgoal" and spec.eef_relative:
        planes = fit_goal_planes(train_episodes) if goal_planes else ()
        spec = replace(
            spec, goal_planes=planes, goal_shifts=fit_goal_shifts(train_episodes, planes=planes)
        )
    return spec


def train_one(task: str, policy_name: str, args: argparse.Namespace) -> dict[str, Any]:
    out = args.out / f"{task}-{policy_name}"
    if (out / "manifest.json").exists() and not args.force:
        manifest: dict[str, Any] = json.loads((out / "manifest.json").read_text())
        print(f"{out}: already trained (delete it or pass --force to retrain)")
        return manifest
    started = time.perf_counter()
    train_eps, held_eps = split_episodes(load_demonstrations(args.data / task))
    # Extra training data, never held out (the held-out metrics stay on clean
    # demonstrations): noise-injected demonstrations, and takeovers of System 1's rollouts.
    extra_successes: dict[str, int] = {}
    for kind, skip in (("noisy", args.no_noisy), ("takeover", args.no_takeover)):
        root = args.data / task / kind
        extra_successes[kind] = 0
        if not skip and any((root / "episodes").glob("*.msgpack")):
            recorded = load_demonstrations(root)
            extra_successes[kind] = sum(e["outcome"]["status"] == "success" for e in recorded)
            train_eps = train_eps + recorded
    spec = feature_spec(
        policy_name,
        train_eps,
        fine_offsets=not args.no_fine_offsets,
        goal_shifts=not args.no_goal_shift,
        goal_planes=args.goal_planes,
        progress_cap=args.progress_cap,
    )
    train_frames = build_frames(train_eps, spec, args.horizon)
    held_frames = build_frames(held_eps, spec, args.horizon)
    print(
        f"{task}/{policy_name}: {len(train_frames)} frames of {len(train_frames.episodes)} "
        f"successful episodes ({extra_successes['noisy']} noise-injected, "
        f"{extra_successes['takeover']} takeovers; {len(held_frames.episodes)} held out), "
        f"{time.perf_counter() - started:.0f} s to build"
    )
    config = TrainingConfig(
        steps=args.steps,
        batch_size=args.batch_size,
        seed=args.seed,
        precision=resolve_precision(args.precision),
    )
    policy_config = PolicyConfig(
        state_dim=spec.state_dim,
        condition_dim=spec.condition_dim,
        horizon=args.horizon,
        done_blind=(spec.progress_index,),
    )

    def progress(step: int, losses: dict[str, float]) -> None:
        shown = " ".join(f"{k} {v:.4f}" for k, v in losses.items())
        print(f"  step {step + 1}/{config.steps}: {shown}", flush=True)

    policy, normalizer, metrics = train_policy(
        train_frames, held_frames, policy_config, config, progress
    )
    extra = {
        "task": task,
        "policy_name": policy_name,
        "training": config.to_json(),
        "metrics": metrics,
        "execution": {"kappa_done": 0.5, "execute_steps": 8, "flow_steps": 10},
        "command": shlex.join(
            [Path(sys.executable).name, "-m", "services.controller.train", *sys.argv[1:]]
        ),
        "data": {
            "root": str(args.data / task),
            "train_episodes": train_frames.episodes,
            "held_out_episodes": held_frames.episodes,
            "noise_injected_successes": extra_successes["noisy"],  # <root>/noisy, own seeds
            "takeover_successes": extra_successes["takeover"],  # <root>/takeover
        },
    }
    save_checkpoint(out, policy, normalizer, spec, extra)
    print(f"{out}: held out {json.dumps(metrics.get('held_out'))}")
    return json.loads((out / "manifest.json").read_text())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", choices=[*TASKS, "all"], default="all")
    parser.add_argument("--policy", choices=[*POLICIES, "all"], default="all")
    parser.add_argument("--steps", type=int, default=TrainingConfig.steps)
    parser.add_argument("--batch-size", type=int, default=TrainingConfig.batch_size)
    parser.add_argument("--horizon", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--precision",
        choices=["auto", *PRECISIONS],
        default="auto",
        help="bfloat16: the layers under CPU autocast, faster on CPUs with bf16 units "
        "(AVX512-BF16, AMX) and many times slower without them; auto (the default) picks "
        "bfloat16 where the CPU has them and float32 elsewhere",
    )
    parser.add_argument("--data", type=Path, default=DATA_DIR)
    parser.add_argument("--out", type=Path, default=CHECKPOINT_DIR)
    parser.add_argument("--threads", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--force", action="store_true", help="retrain finished checkpoints")
    parser.add_argument(
        "--no-fine-offsets", action="store_true", help="ablation: without the clipped offsets"
    )
    parser.add_argument(
        "--no-goal-shift",
        action="store_true",
        help="ablation: goal points as back-projected onto the table, without the per-verb "
        "shift fitted on the training demonstrations (FeatureSpec.goal_shifts)",
    )
    parser.add_argument(
        "--goal-planes",
        action="store_true",
        help="goal points back-projected onto a plane fitted per verb, the shifts fitted "
        "there (FeatureSpec.goal_planes; nearer offline, not better in closed loop: "
        "docs/controller.md)",
    )
    parser.add_argument(
        "--progress-cap",
        type=int,
        default=None,
        help="ticks of the edge's progress the policy sees, constant after "
        "(FeatureSpec.progress_cap; default: the policy's own)",
    )
    parser.add_argument(
        "--no-noisy",
        action="store_true",
        help="leave out the noise-injected demonstrations (`make data` writes them to "
        "<data>/<task>/noisy/)",
    )
    parser.add_argument(
        "--no-takeover",
        action="store_true",
        help="leave out the takeovers of System 1's rollouts (`python -m "
        "pipelines.takeovers` writes them to <data>/<task>/takeover/)",
    )
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    tasks = TASKS if args.task == "all" else (args.task,)
    policies = list(POLICIES) if args.policy == "all" else [args.policy]
    for task in tasks:
        for name in policies:
            train_one(task, name, args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
