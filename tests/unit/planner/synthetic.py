"""A tiny synthetic D_sys2 in the format of pipelines/vine_data/datasets.py: a block task with two
paths from the same start. Moving the red block into the bowl succeeds; the blue block is
knocked over on the way and the episode fails at its second step."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from services.planner.engine.text.scene_delta import canonical

INSTRUCTION = "put a block in the bowl"

START = (
    "gripper open at (10, 10)\n"
    "blue block at (40, 30) box [35 25 45 35]\n"
    "bowl at (60, 30)\n"
    "red block at (20, 30) box [15 25 25 35]\n"
    "red block left of blue block"
)


def holding(color: str) -> str:
    """In `canonical` order, as training and search put every node (search_model's calls
    read nodes in that order)."""
    other = "blue" if color == "red" else "red"
    return canonical(
        f"gripper closed at (20, 12)\n"
        f"{color} block at (20, 12) box [15 7 25 17]\n"
        f"bowl at (60, 30)\n"
        f"{other} block at (40, 30) box [35 25 45 35]\n"
        f"gripper grasped {color} block"
    )


def placed(color: str) -> str:
    other = "blue" if color == "red" else "red"
    return canonical(
        f"gripper open at (60, 20)\n"
        f"{color} block at (60, 30) box [55 25 65 35]\n"
        f"bowl at (60, 30)\n"
        f"{other} block at (40, 30) box [35 25 45 35]\n"
        f"{color} block inside bowl"
    )


def fallen(color: str) -> str:
    return placed(color).replace(f"{color} block inside bowl", f"{color} block on table")


def episode_rows(index: int, color: str) -> list[dict[str, Any]]:
    success = color == "red"
    nodes = [START, holding(color), placed(color) if success else fallen(color)]
    edges = [f"grasp({color} block)", f"place({color} block, bowl)"]
    status = "success" if success else "failure"
    return [
        {
            "episode": index,
            "step": k,
            "task": "blocks",
            "config": "one",
            "split": "seen",
            "instruction": INSTRUCTION,
            "path": [color],
            "history": edges[:k],
            "node": nodes[k],
            "edge": edges[k],
            "next_node": nodes[k + 1],
            "terminal": k == 1,
            "outcome": status if k == 1 else "running",
            "episode_outcome": status,
        }
        for k in range(2)
    ]


def rows(episodes: int = 10) -> list[dict[str, Any]]:
    """Alternating red (success) and blue (failure) episodes."""
    out: list[dict[str, Any]] = []
    for i in range(episodes):
        out += episode_rows(i, "red" if i % 2 == 0 else "blue")
    return out


def write(path: Path, episodes: int = 10) -> Path:
    path.write_text("".join(json.dumps(r) + "\n" for r in rows(episodes)))
    return path


def tiny_config(variant: str = "full", context_length: int = 160) -> Any:
    """A model that learns this task in about 3 s on one thread (tests only)."""
    from services.planner.engine.training.training import TrainingConfig

    return TrainingConfig(
        variant=variant,
        steps=250,
        d_model=32,
        n_layers=1,
        n_heads=2,
        context_length=context_length,
        batch_size=8,
        learning_rate=3e-3,
        warmup_steps=5,
        holdout_fraction=0.0,
    )
