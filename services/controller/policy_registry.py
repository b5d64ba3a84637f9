"""The trained policies on disk: one folder `<task>-<policy>` per checkpoint (`make train`),
found at start and loaded on first use; an unknown one is a 404 listing what is there."""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import Any

from services.controller.engine.checkpoint import MANIFEST, LoadedPolicy, load_checkpoint
from shared.problem import ProblemError

POLICY_NAMES = ("subgoal", "flat")


def _split(folder: str) -> tuple[str, str] | None:
    task, _, policy = folder.rpartition("-")
    return (task, policy) if task and policy in POLICY_NAMES else None


class PolicyRegistry:
    def __init__(self, directory: Path) -> None:
        self.directory = directory
        self.manifests: dict[tuple[str, str], dict[str, Any]] = {}
        self._loaded: dict[tuple[str, str], LoadedPolicy] = {}
        self._lock = threading.Lock()
        if directory.is_dir():
            for path in sorted(directory.iterdir()):
                key = _split(path.name)
                if key and (path / MANIFEST).exists():
                    self.manifests[key] = json.loads((path / MANIFEST).read_text())

    def available(self) -> list[str]:
        return [f"{t}-{p}" for t, p in sorted(self.manifests)]

    def require(self, task: str, policy: str) -> None:
        if (task, policy) not in self.manifests:
            known = ", ".join(self.available()) or "none (run `make train`)"
            raise ProblemError(404, f"no trained policy {task}-{policy}; available: {known}")

    def get(self, task: str, policy: str) -> LoadedPolicy:
        """Loaded on first use (blocking: call it off the event loop)."""
        self.require(task, policy)
        key = (task, policy)
        with self._lock:
            if key not in self._loaded:
                self._loaded[key] = load_checkpoint(self.directory / f"{task}-{policy}")
            return self._loaded[key]
