"""Files written so that a killed process never leaves a half-written one: into a
`.partial` sibling, then renamed over the target (atomic on one filesystem)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any


def write_text_atomic(path: Path, text: str) -> None:
    partial = path.with_suffix(path.suffix + ".partial")
    partial.write_text(text)
    os.replace(partial, path)


def write_json_atomic(path: Path, data: Any, *, indent: int | None = 2) -> None:
    write_text_atomic(path, json.dumps(data, indent=indent, ensure_ascii=False))
