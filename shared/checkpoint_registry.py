"""Trained checkpoints on disk, for a model service: one folder `<task>-<name>` per
checkpoint (written by `make train`), found at start from their manifests and loaded on
first use. Several folders may be searched, in order, each checkpoint taken from the first
that holds it: `make train`'s output over the small committed ones, so a partial training
run (say Chain alone) hides only the checkpoints it wrote. An unknown (task, name) is a 404
that lists what is there, so a fresh clone without checkpoints answers clearly. The planner
(variants) and the controller (policies) are the two users."""

from __future__ import annotations

import json
import threading
from collections.abc import Callable, Collection, Sequence
from pathlib import Path
from typing import Any, Generic, TypeVar

from shared.domain_errors import NotFound

LoadedT = TypeVar("LoadedT")
MANIFEST = "manifest.json"


class UnknownCheckpoint(NotFound):
    """No trained checkpoint of that task and name in any searched folder."""


class CheckpointRegistry(Generic[LoadedT]):
    def __init__(
        self,
        directories: Sequence[Path],
        *,
        names: Collection[str],
        loader: Callable[[Path], LoadedT],
        noun: str,
        separator: str,
    ) -> None:
        """`names` are the folder suffixes that count (variants, policies); `noun` and
        `separator` only shape the messages (`no trained planner plug_insertion/full`).
        A folder missing from `directories` is skipped: a fresh clone has no `make train`
        output yet."""
        self.names = frozenset(names)
        self.loader = loader
        self.noun = noun
        self.separator = separator
        self.manifests: dict[tuple[str, str], dict[str, Any]] = {}
        self.folders: dict[tuple[str, str], Path] = {}
        self._loaded: dict[tuple[str, str], LoadedT] = {}
        self._lock = threading.Lock()
        for directory in directories:
            if not directory.is_dir():
                continue
            for path in sorted(directory.iterdir()):
                key = self._split(path.name)
                if key and key not in self.folders and (path / MANIFEST).exists():
                    self.manifests[key] = json.loads((path / MANIFEST).read_text())
                    self.folders[key] = path

    def _split(self, folder: str) -> tuple[str, str] | None:
        task, _, name = folder.rpartition("-")
        return (task, name) if task and name in self.names else None

    def available(self) -> list[str]:
        return [f"{t}{self.separator}{n}" for t, n in sorted(self.manifests)]

    def require(self, task: str, name: str) -> None:
        """UnknownCheckpoint for one that is not on disk; cheap, loads nothing."""
        if (task, name) not in self.manifests:
            known = ", ".join(self.available()) or "none (run `make train`)"
            raise UnknownCheckpoint(
                f"no trained {self.noun} {task}{self.separator}{name}; available: {known}"
            )

    def get(self, task: str, name: str) -> LoadedT:
        """The checkpoint, loaded on first use (blocking: call it off the event loop)."""
        self.require(task, name)
        key = (task, name)
        with self._lock:  # loaded once even when two requests ask at the same time
            if key not in self._loaded:
                self._loaded[key] = self.loader(self.folders[key])
            return self._loaded[key]
