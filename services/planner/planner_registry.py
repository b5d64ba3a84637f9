"""The trained planners on disk: one folder `<task>-<variant>` per checkpoint (written by
`make train`), found at start and loaded on first use. An unknown (task, variant) is a 404
that lists what is there, so a fresh clone without checkpoints answers clearly."""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import Any

from services.planner.engine.checkpoint import MANIFEST, LoadedPlanner, load_checkpoint
from services.planner.engine.variants import VARIANTS
from shared.problem import ProblemError


def _split(folder: str) -> tuple[str, str] | None:
    task, _, variant = folder.rpartition("-")
    return (task, variant) if task and variant in VARIANTS else None


class PlannerRegistry:
    def __init__(self, directory: Path) -> None:
        self.directory = directory
        self.manifests: dict[tuple[str, str], dict[str, Any]] = {}
        self._loaded: dict[tuple[str, str], LoadedPlanner] = {}
        self._lock = threading.Lock()
        if directory.is_dir():
            for path in sorted(directory.iterdir()):
                key = _split(path.name)
                if key and (path / MANIFEST).exists():
                    self.manifests[key] = json.loads((path / MANIFEST).read_text())

    def available(self) -> list[str]:
        return [f"{t}/{v}" for t, v in sorted(self.manifests)]

    def require(self, task: str, variant: str) -> None:
        """404 for a planner that is not on disk; cheap, loads nothing."""
        if (task, variant) not in self.manifests:
            known = ", ".join(self.available()) or "none (run `make train`)"
            raise ProblemError(404, f"no trained planner {task}/{variant}; available: {known}")

    def get(self, task: str, variant: str) -> LoadedPlanner:
        """The planner, loaded on first use (blocking: call it off the event loop)."""
        self.require(task, variant)
        key = (task, variant)
        with self._lock:  # loaded once even when two requests ask at the same time
            if key not in self._loaded:
                self._loaded[key] = load_checkpoint(self.directory / f"{task}-{variant}")
            return self._loaded[key]
