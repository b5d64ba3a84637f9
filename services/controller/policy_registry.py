"""The trained policies on disk: `<task>-<policy>` folders (shared/checkpoint_registry.py),
loaded on first use; an unknown one is a 404 listing what is there."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from services.controller.engine.checkpoint import LoadedPolicy, load_checkpoint
from shared.checkpoint_registry import CheckpointRegistry

POLICY_NAMES = ("subgoal", "flat", "flat_blind")


class PolicyRegistry(CheckpointRegistry[LoadedPolicy]):
    def __init__(self, directories: Sequence[Path]) -> None:
        super().__init__(
            directories, names=POLICY_NAMES, loader=load_checkpoint, noun="policy", separator="-"
        )
