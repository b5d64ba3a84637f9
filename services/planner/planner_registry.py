"""The trained planners on disk: `<task>-<variant>` folders (shared/checkpoint_registry.py),
loaded on first use; an unknown (task, variant) is a 404 listing what is there."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from services.planner.engine.checkpoint import LoadedPlanner, load_checkpoint
from services.planner.engine.variants import VARIANTS
from shared.checkpoint_registry import CheckpointRegistry


class PlannerRegistry(CheckpointRegistry[LoadedPlanner]):
    def __init__(self, directories: Sequence[Path]) -> None:
        super().__init__(
            directories, names=VARIANTS, loader=load_checkpoint, noun="planner", separator="/"
        )
