"""Render a scripted demonstration to an mp4: the third-person camera every other tick
(10 fps), captioned with the active subgoal and, at the end, the outcome.

    python -m pipelines.vine_data.video --task plug_insertion --config strip3-flap-next-centre \\
        --path small,round,rectangular --out docs/media/plug_insertion_success.mp4
"""

from __future__ import annotations

import argparse
import asyncio
import sys
from pathlib import Path

import cv2
import numpy as np

from sim.core.rendering import process_renderer
from sim.core.scripted.scripts import run_script
from sim.core.scripted.teleop import OperatorStyle
from sim.core.tasks import load_task
from sim.core.tasks.base import State

WIDTH, HEIGHT, EVERY = 480, 360, 2


def _caption(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    bgr = cv2.cvtColor(frame, cv2.COLOR_RGB2BGR)
    for i, line in enumerate(lines):
        cv2.putText(
            bgr,
            line,
            (8, 20 + 18 * i),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.5,
            (255, 255, 255),
            1,
            cv2.LINE_AA,
        )
    return bgr


def render_demo(
    task_name: str, config: str, path: tuple[str, ...], seed: int, out: Path, sigma: float = 0.0
) -> str:
    task = load_task(task_name)
    state = task.reset(seed, task.config(config))
    renderer = process_renderer()
    out.parent.mkdir(parents=True, exist_ok=True)
    writer = cv2.VideoWriter(str(out), cv2.VideoWriter.fourcc(*"mp4v"), 20 / EVERY, (WIDTH, HEIGHT))
    current = {"label": ""}

    def frame(now: State, extra: str = "") -> None:
        image = asyncio.run(renderer.rgb(now, "scene", WIDTH, HEIGHT))
        writer.write(_caption(image, [now.config.instruction, current["label"], extra]))

    def on_tick(before: State, action: np.ndarray, after: State) -> None:
        if after.tick % EVERY == 0:
            frame(after)

    def on_keyframe(now: State, label: str) -> None:
        current["label"] = label

    rng = np.random.default_rng(seed)
    style = OperatorStyle(position_sigma=sigma)
    op = run_script(task, state, path, rng, style, on_tick, on_keyframe)
    outcome = op.state.outcome
    for _ in range(20):  # hold the last frame for two seconds with the outcome
        frame(op.state, f"{outcome.status.upper()}: {outcome.reason}")
    writer.release()
    return outcome.status


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", required=True)
    parser.add_argument("--config", required=True)
    parser.add_argument("--path", required=True, help="comma-separated order, or a strategy")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sigma", type=float, default=0.0, help="operator aim error (m)")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    status = render_demo(
        args.task, args.config, tuple(args.path.split(",")), args.seed, args.out, args.sigma
    )
    print(f"{args.out}: {status}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
