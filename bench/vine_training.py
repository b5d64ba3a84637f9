"""System 1's training step in each precision, side by side on this CPU: steps/s of the
flow-matching policy (`training.training_step`, the step services/controller/train.py runs,
on random batches of its feature sizes, so data loading is not timed) in float32 and under
bfloat16 autocast, taking turns, and the time a default run of TrainingConfig.steps would
take per core. Also what `--precision auto` (train.py's and make train's default) picks
here.

    .venv/bin/python bench/vine_training.py [--steps 40] [--rounds 3] [--threads 1]

Where the CPU has no bf16 units (AVX2-only x86), bfloat16 autocast is emulated and many
times slower than float32; where it has them (AVX512-BF16, AMX), it is the faster one.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import torch
from _processes import LOG_DIR  # noqa: F401  (puts the repository on sys.path)

from services.controller.engine.features import FeatureSpec
from services.controller.engine.policy import FlowMatchingPolicy, PolicyConfig
from services.controller.engine.training import PRECISIONS, TrainingConfig, training_step
from shared.cpu_features import cpu_has_bf16, resolve_precision


def steps_per_second(policy: FlowMatchingPolicy, precision: str, steps: int, batch: int) -> float:
    config = replace(TrainingConfig(), precision=precision)
    optimizer = torch.optim.AdamW(policy.parameters(), lr=config.learning_rate)
    generator = torch.Generator().manual_seed(0)
    spec = policy.config
    tensors = {
        "state": torch.randn(batch, spec.state_dim),
        "condition": torch.randn(batch, spec.condition_dim),
        "chunk": torch.randn(batch, spec.horizon, spec.action_dim),
        "done": (torch.rand(batch) < 0.1).float(),
    }
    started = 0.0
    for step in range(steps + 3):  # three warm-up steps
        if step == 3:
            started = time.perf_counter()
        training_step(policy, optimizer, tensors, config, generator)
    return steps / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    spec = FeatureSpec()
    policy = FlowMatchingPolicy(PolicyConfig(spec.state_dim, spec.condition_dim))
    defaults = TrainingConfig()
    rates: dict[str, list[float]] = {p: [] for p in PRECISIONS}
    for _ in range(args.rounds):  # alternating, so load from elsewhere hits both alike
        for precision in PRECISIONS:
            rates[precision].append(
                steps_per_second(policy, precision, args.steps, defaults.batch_size)
            )
    auto = resolve_precision("auto")
    print(
        f"System 1 training, batch {defaults.batch_size}, {args.threads} thread(s); "
        f"bf16 units: {'yes' if cpu_has_bf16() else 'no'}; --precision auto picks {auto}"
    )
    print(f"{'precision':<10} {'steps/s (median)':>17} {'range':>13} {'default run':>12}")
    for precision, seen in rates.items():
        median = statistics.median(seen)
        minutes = defaults.steps / median / 60
        span = f"{min(seen):.1f}-{max(seen):.1f}"
        print(f"{precision:<10} {median:>17.1f} {span:>13} {minutes:>8.0f} min")


if __name__ == "__main__":
    main()
